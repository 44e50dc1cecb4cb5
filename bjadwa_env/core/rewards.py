"""The reward: progress along the reference path, goal bonus, collision penalty, time and comfort.

    r = w_progress · Δs⁺ + w_goal · [goal] + w_collision · [collision] + w_time
        + w_accel · (Δv / (a_max·dt))² + w_steer · (Δδ / (δ̇_max·dt))²

``Δs⁺`` is the new arc length gained along the reference path this step (the running maximum of
the projected arc length increases; driving back and forth earns nothing twice). The comfort
ratios are at most 1, as the vehicle model limits ``Δv`` and ``Δδ`` per step. Every term is
reported in ``info["reward_terms"]``.
"""

from __future__ import annotations

from bjadwa_env.config import RewardConfig


def reward_terms(w: RewardConfig, gained: float, reached: bool, collided: bool, dv: float, ddelta: float,
                 max_dv: float, max_ddelta: float) -> dict[str, float]:
    """Each weighted term of one step's reward (sum them for the reward)."""
    return {
        "progress": float(w.progress * gained),
        "goal": float(w.goal) if reached else 0.0,
        "collision": float(w.collision) if collided else 0.0,
        "time": float(w.time),
        "comfort": float(w.comfort_accel * (dv / max_dv) ** 2 + w.comfort_steer * (ddelta / max_ddelta) ** 2),
    }
