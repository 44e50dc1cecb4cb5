"""The paper's fusion of global planning and the DWA (§2.3, Fig. 6): :class:`BJADWAPlanner`.

One module per part, the paper's first, then ours:

1. **Global path** (:mod:`planners.fusion.global_path`, the paper's). BJA* on the grid inflated
   by half the car's width (falling back to the raw grid when the inflated one disconnects start
   and goal; a way round one-cell passages is preferred when it is not much longer), then
   post-processing (key nodes, redundant-node removal, cubic Bézier corners) and the elastic band
   (ours: :func:`planners.smoothing.relax_path`) into the reference path, a world polyline in
   metres (:mod:`planners.fusion.reference`).
2. **Local tracking** (:mod:`planners.fusion.planner`, the paper's). Each control step the car is
   projected onto the reference path (its progress ``s`` only moves forward, within a window), and
   the DWA gets the stretch of path ahead (for the path tangent θ_p of Eq. 10 and each rollout's
   local goal, a point ``lookahead`` beyond the projection of the rollout's end — Eq. 11's θ_g, and
   the classic DWA's heading goal) and the look-ahead point at ``s + horizon·v_max + lookahead``
   (beyond every rollout).
3. **Global correction** (:mod:`planners.fusion.replanning`, the paper's, with a blocked trigger
   of ours). The reference path is replanned from the car's position when the car strays from it,
   and — with the blocking movers marked as obstacles (:mod:`planners.fusion.masks`) — when the car
   has been held for a while.
4. **Gap acceptance** (:mod:`planners.fusion.gap`, ours). A stop line before a stretch of path that
   a mover will occupy while the car would be there, and detours round the movers' sweeps.
5. **Recovery** (:mod:`planners.fusion.recovery`, ours). A stalled car backs up (or drives on) and
   replans: off a yielding mover's patrol line, or with the stretch ahead closed (the stuck
   breaker).

The parameters of every part are in :class:`FusionConfig` (:mod:`planners.fusion.config`). The
planner knows nothing of Gymnasium: :class:`agents.expert.ExpertPolicy` wraps it for the env.
"""

from planners.fusion.config import CLASSIC_FUSION, FusionConfig
from planners.fusion.planner import BJADWAPlanner, FusionStep

__all__ = ["BJADWAPlanner", "CLASSIC_FUSION", "FusionConfig", "FusionStep"]
