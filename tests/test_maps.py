"""Built-in maps: sizes, endpoints, connectivity, errors."""

from __future__ import annotations

import numpy as np
import pytest

from planners import plan
from planners.maps import BUILTIN_MAPS, builtin_endpoints, builtin_map


@pytest.mark.parametrize("name", sorted(BUILTIN_MAPS))
def test_builtin_start_and_goal_are_free_and_connected(name):
    grid = builtin_map(name)
    start, goal = builtin_endpoints(name)
    assert grid.is_free(start) and grid.is_free(goal)
    result = plan(grid, start, goal, method="dijkstra")
    assert result.success, result.reason
    assert tuple(result.path[0]) == start and tuple(result.path[-1]) == goal
    # the maps have obstacles in the way: the straight line is not the answer
    assert result.length > np.hypot(goal[0] - start[0], goal[1] - start[1]) + 1e-9


@pytest.mark.parametrize(("name", "size"), [("map4", 20), ("map5", 30), ("map2", 40), ("map1", 50)])
def test_builtin_sizes_follow_the_paper(name, size):
    grid = builtin_map(name)
    assert grid.shape == (size, size)
    assert 0.1 < grid.blocked.mean() < 0.5


def test_builtin_resolution_and_name():
    grid = builtin_map("map4", resolution=0.5)
    assert grid.resolution == 0.5 and grid.name == "map4"
    assert grid.extent == (10.0, 10.0)


def test_unknown_builtin_lists_the_names():
    with pytest.raises(ValueError, match=r"unknown built-in map 'nope'.*map4.*map5"):
        builtin_map("nope")
    with pytest.raises(ValueError, match="map5"):
        builtin_endpoints("map9")
