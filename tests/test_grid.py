import numpy as np
import pytest

from planners import GridMap, load_scenarios, map_for_scenario, segment_is_free, supercover
from planners.movingai import read_map


def test_cell_world_round_trip():
    g = GridMap.from_array(np.zeros((4, 6), bool), resolution=0.5)
    cells = np.array([[0, 0], [5, 3], [2, 1]])
    world = g.cell_to_world(cells)
    assert np.allclose(world[1], [2.75, 1.75])
    assert np.array_equal(g.world_to_cell(world), cells)
    # any point inside a cell maps back to it
    assert np.array_equal(g.world_to_cell(np.array([[0.01, 0.49], [2.99, 1.99]])), [[0, 0], [5, 3]])


def test_ascii_indexing_is_x_column_y_row():
    g = GridMap.from_ascii("..#\n...\n#..")
    assert g.blocked.shape == (3, 3)
    assert not g.is_free((2, 0)) and not g.is_free((0, 2)) and g.is_free((0, 0))


def test_ascii_bad_character_names_line_and_column():
    with pytest.raises(ValueError, match="line 2, column 3"):
        GridMap.from_ascii("...\n..?\n...")


def test_check_cell_errors_name_the_cell():
    g = GridMap.from_ascii("..#\n...")
    with pytest.raises(ValueError, match=r"start \(x=5, y=0\) is outside"):
        g.check_cell((5, 0), "start")
    with pytest.raises(ValueError, match=r"goal \(x=2, y=0\) is a blocked cell"):
        g.check_cell((2, 0), "goal")


def test_supercover_diagonal_touches_both_orthogonals():
    cells = {tuple(c) for c in supercover((0, 0), (1, 1)).tolist()}
    assert cells == {(0, 0), (1, 0), (0, 1), (1, 1)}
    b = np.zeros((3, 3), bool)
    b[0, 1] = True  # cell (1, 0)
    assert not segment_is_free(b, 0, 0, 1, 1)
    assert segment_is_free(b, 0, 1, 1, 2)


def test_supercover_matches_closed_square_intersection():
    rng = np.random.default_rng(1)

    def touches(a, b, cx, cy):
        p0 = np.array(a, float) + 0.5
        d = np.array(b, float) + 0.5 - p0
        t0, t1 = 0.0, 1.0
        for p, q in ((-d[0], p0[0] - cx), (d[0], cx + 1 - p0[0]),
                     (-d[1], p0[1] - cy), (d[1], cy + 1 - p0[1])):
            if p == 0:
                if q < 0:
                    return False
            elif p < 0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
        return t0 <= t1 + 1e-12

    for _ in range(500):
        a = tuple(int(v) for v in rng.integers(0, 9, 2))
        b = tuple(int(v) for v in rng.integers(0, 9, 2))
        got = {tuple(c) for c in supercover(a, b).tolist()}
        want = {(cx, cy) for cx in range(-1, 11) for cy in range(-1, 11) if touches(a, b, cx, cy)}
        assert got == want, (a, b)


def test_movingai_quirks(movingai_dir, tmp_path):
    crlf = read_map(movingai_dir / "street" / "Boston_0_256.map")
    assert crlf.shape == (256, 256)
    assert map_for_scenario(movingai_dir / "mapf" / "empty-8-8-even-10.scen").name == "empty-8-8.map"
    prefixed = tmp_path / "x.map.scen"
    prefixed.write_text("version 1.0\n0\tmaps/dao/arena.map\t49\t49\t19\t26\t19\t29\t3.000\n")
    (s,) = load_scenarios(prefixed)
    assert s.map_name == "arena.map" and s.start == (19, 26) and s.optimal_length == 3.0


def test_malformed_files_name_file_and_line(tmp_path):
    bad_map = tmp_path / "bad.map"
    bad_map.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.?.\n")
    with pytest.raises(ValueError, match=r"bad\.map: line 6, column 2"):
        read_map(bad_map)
    short = tmp_path / "short.map"
    short.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n..\n")
    with pytest.raises(ValueError, match=r"short\.map: line 6: map row has 2 characters"):
        read_map(short)
    bad_scen = tmp_path / "bad.map.scen"
    bad_scen.write_text("version 1\n0\tbad.map\t3\t2\t0\t0\tx\t1\t2.0\n")
    with pytest.raises(ValueError, match=r"bad\.map\.scen: line 2"):
        load_scenarios(bad_scen)


def test_inflation_and_clearance():
    g = GridMap.from_ascii(".....\n..#..\n.....", resolution=2.0)
    assert g.clearance[1, 2] == 0.0
    assert g.clearance[1, 0] == pytest.approx(2.0)  # map border counts as blocked
    infl = g.inflated(1.0)
    assert infl[1, 1] and infl[1, 3] and infl[1, 2]
    assert g.inflated(1.0) is infl
