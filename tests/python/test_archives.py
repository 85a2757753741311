"""miqd.GridArchive and miqd.CvtArchive against truths worked out here: hand-computed cells,
winners and improvements, numpy's sums and nearest centroids, and a pure-Python copy of
the documented random stream (xoshiro256** seeded by SplitMix64, Lemire's bounded draw)
for sample()."""
import threading

import numpy as np
import pytest

import miqd
from conftest import PyRng

S = miqd.InsertStatus


def grid2x2(solution_dim=3):
    return miqd.GridArchive([2, 2], [(0, 1), (0, 1)], solution_dim=solution_dim)


def snapshot(archive):
    """Everything observable about an archive's contents, for equality checks."""
    e = archive.elites()
    return (len(archive), archive.stats(), {k: v.copy() for k, v in e.items()})


def assert_same(a, b):
    assert a[0] == b[0]
    assert a[1] == pytest.approx(b[1], nan_ok=True)
    for k in a[2]:
        np.testing.assert_array_equal(a[2][k], b[2][k])


def filled_archive(seed=0, n=200):
    rng = np.random.default_rng(seed)
    archive = miqd.GridArchive([4, 5], [(-1, 1), (0, 10)], solution_dim=3)
    archive.add(rng.normal(size=(n, 3)), rng.normal(size=n),
                rng.uniform([-1.2, -1], [1.2, 11], size=(n, 2)))
    return archive


# --- cells -------------------------------------------------------------------------------

def test_grid_cells_hand_worked_with_boundaries():
    a = grid2x2()
    assert a.cells == 4 and a.shape == (2, 2) and a.descriptor_dim == 2 and a.solution_dim == 3
    cases = {
        (0.0, 0.0): 0,
        (0.49, 0.51): 1,    # row-major: i0 * 2 + i1
        (0.5, 0.0): 2,      # a bin edge belongs to the upper bin
        (0.5, 0.5): 3,
        (1.0, 1.0): 3,      # the upper bound is in the last bin
        (0.25, 0.75): 1,
        (-3.0, 0.2): 0,     # outside the ranges: the edge cell
        (2.0, -1.0): 2,
        (1e30, 1e30): 3,
    }
    d = np.array(list(cases), dtype=np.float32)
    np.testing.assert_array_equal(a.index_of(d), list(cases.values()))
    for desc, cell in cases.items():
        assert a.index_of_single(desc) == cell
    # A float32 a few ulps below an edge counts as on it (documented: four ulps of slack);
    # a value clearly below stays in the lower bin.
    just_below = np.nextafter(np.float32(0.5), np.float32(0))
    assert a.index_of_single([just_below, 0.0]) == 2
    assert a.index_of_single([0.4999, 0.0]) == 0


def test_grid_cells_match_numpy_away_from_edges():
    rng = np.random.default_rng(1)
    cells, lo, hi = np.array([3, 4]), np.array([-1.0, 10.0]), np.array([2.0, 20.0])
    a = miqd.GridArchive(cells, list(zip(lo, hi)), solution_dim=1)
    d = rng.uniform(lo - 0.5, hi + 0.5, size=(2000, 2)).astype(np.float32)
    x = (d.astype(np.float64) - lo) / (hi - lo) * cells
    inside = np.abs(x - np.round(x)) > 1e-4          # no value near a bin edge
    d = d[inside.all(axis=1)]
    x = x[inside.all(axis=1)]
    idx = np.clip(np.floor(x).astype(int), 0, cells - 1)
    np.testing.assert_array_equal(a.index_of(d), np.ravel_multi_index(idx.T, cells))
    np.testing.assert_array_equal(a.lower_bounds, lo)
    np.testing.assert_array_equal(a.upper_bounds, hi)
    np.testing.assert_array_equal(a.ranges, np.stack([lo, hi], axis=1))


def test_grid_default_ranges_are_the_unit_box():
    a = miqd.GridArchive([3], solution_dim=1)
    np.testing.assert_array_equal(a.ranges, [[0.0, 1.0]])
    np.testing.assert_array_equal(a.index_of([[0.1], [0.5], [0.99], [7.0]]), [0, 1, 2, 2])


def test_cvt_cells_are_the_nearest_centroid():
    rng = np.random.default_rng(2)
    ranges = [(0, 1), (-2, 2), (5, 6)]
    a = miqd.CvtArchive(64, ranges, solution_dim=2, samples=4000, seed=5)
    c = a.centroids
    assert c.shape == (64, 3) and c.dtype == np.float32 and not c.flags.writeable
    lo, hi = np.array(ranges, dtype=float).T
    assert np.all(c >= lo) and np.all(c <= hi)        # centroids are means of points in the box
    d = rng.uniform(lo - 1, hi + 1, size=(3000, 3)).astype(np.float32)
    dist = ((d[:, None, :].astype(np.float64) - c[None, :, :]) ** 2).sum(axis=2)
    got = a.index_of(d)
    order = np.sort(dist, axis=1)
    clear = order[:, 1] - order[:, 0] > 1e-5 * (1 + order[:, 0])
    np.testing.assert_array_equal(got[clear], dist[clear].argmin(axis=1))
    # Where two centroids are (nearly) equidistant, float32 rounding may pick either.
    chosen = dist[np.arange(len(d)), got]
    assert np.all(chosen <= order[:, 0] * (1 + 1e-5) + 1e-9)
    assert clear.mean() > 0.99


def test_cvt_is_reproducible_for_a_seed_and_takes_its_dimension():
    a = miqd.CvtArchive(20, solution_dim=1, samples=500, seed=9)
    b = miqd.CvtArchive(20, solution_dim=1, samples=500, seed=9)
    c = miqd.CvtArchive(20, solution_dim=1, samples=500, seed=10)
    np.testing.assert_array_equal(a.centroids, b.centroids)
    assert not np.array_equal(a.centroids, c.centroids)
    assert a.centroids is a.centroids                  # one read-only copy, made once
    assert a.descriptor_dim == 2                       # the library's default without ranges
    np.testing.assert_array_equal(a.ranges, [[0, 1], [0, 1]])
    assert (a.samples, a.iterations, a.seed) == (500, 30, 9)
    assert miqd.CvtArchive(5, solution_dim=1, descriptor_dim=4, samples=50).centroids.shape == (5, 4)
    # iterations=0 keeps the first `cells` samples as centroids.
    k0 = miqd.CvtArchive(8, solution_dim=1, samples=100, iterations=0)
    assert k0.iterations == 0 and k0.centroids.shape == (8, 2)


def test_cvt_from_given_centroids(tmp_path):
    """Centroids of one's own: hand-worked cells, and those of a k-means archive given back."""
    centroids = np.array([[0.5, 0.25], [1.5, 0.25], [1.0, 0.75]])
    a = miqd.CvtArchive(ranges=[(0, 2), (0, 1)], solution_dim=2, centroids=centroids)
    np.testing.assert_array_equal(a.centroids, centroids.astype(np.float32))
    assert (len(a.centroids), a.samples, a.iterations) == (3, 3, 0)
    np.testing.assert_array_equal(a.index_of(np.array([[0.1, 0.1], [1.9, 0.0], [1.0, 0.9], [5.0, -3.0]])),
                                  [0, 1, 2, 1])
    out = a.add(np.ones((2, 2)), [1.0, 2.0], [[0.4, 0.3], [1.1, 0.8]])
    np.testing.assert_array_equal(out["cells"], [0, 2])
    a.save(tmp_path / "given.bin")
    np.testing.assert_array_equal(miqd.CvtArchive.from_file(tmp_path / "given.bin").centroids, a.centroids)
    # an archive built from another's centroids puts every descriptor in the same cell
    k = miqd.CvtArchive(50, [(0, 1), (-2, 2)], solution_dim=1, samples=2000, seed=4)
    same = miqd.CvtArchive(50, [(0, 1), (-2, 2)], solution_dim=1, descriptor_dim=2, centroids=k.centroids)
    d = np.random.default_rng(1).uniform([-0.5, -3], [1.5, 3], size=(2000, 2))
    np.testing.assert_array_equal(same.index_of(d), k.index_of(d))


@pytest.mark.parametrize("kwargs, message", [
    (dict(centroids=[[0.5, 0.5], [1.5, 0.5]]), "centroid 1 component 0 is 1.5"),
    (dict(centroids=[[0.5, np.nan]]), "centroid 0 component 1"),
    (dict(centroids=[[0.5, 0.5]], cells=2), "cells is 2 but centroids has 1 rows"),
    (dict(centroids=[[0.5, 0.5]], descriptor_dim=3), "descriptor_dim is 3 but centroids has 2 columns"),
    (dict(centroids=[[0.5, 0.5]], seed=1), "leave them out"),
    (dict(centroids=[0.5, 0.5]), "centroids must have shape"),
    (dict(centroids=np.zeros((0, 2))), "need \\(cells >= 1"),
    (dict(centroids=[[0.5, 0.5]], ranges=[(0, 1)]), "ranges has 1"),
    (dict(), "give cells"),
])
def test_cvt_centroids_refused_with_the_argument_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        miqd.CvtArchive(solution_dim=1, **kwargs)


# --- insertion ---------------------------------------------------------------------------

def test_batch_winner_status_and_improvement_hand_worked():
    a = grid2x2()
    sol = np.arange(15, dtype=np.float32).reshape(5, 3)
    r = a.add(sol, [1.0, 3.0, 2.0, 0.5, 0.5],
              [[0.1, 0.1], [0.2, 0.3], [0.4, 0.4], [0.9, 0.9], [0.8, 0.8]])
    # Rows 0-2 share cell 0: row 1 (objective 3) wins; rows 3 and 4 tie in cell 3: the
    # earlier row wins.
    np.testing.assert_array_equal(r["cells"], [0, 0, 0, 3, 3])
    np.testing.assert_array_equal(r["status"], [S.REJECTED, S.ADDED, S.REJECTED, S.ADDED, S.REJECTED])
    # Cells were empty before the call: the improvement is the raw objective for every row.
    np.testing.assert_array_equal(r["improvement"], [1.0, 3.0, 2.0, 0.5, 0.5])
    assert r["status"].dtype == np.int32 and r["cells"].dtype == np.int64
    assert a.elite(0)["objective"] == 3.0
    np.testing.assert_array_equal(a.elite(0)["solution"], sol[1])
    np.testing.assert_array_equal(a.elite(3)["solution"], sol[3])
    assert a.elite(1) is None and a.elite(2) is None

    # Against occupants: improved, tied (the occupant stays), worse.
    r = a.add(np.ones((3, 3)), [4.5, 0.5, 0.25], [[0.0, 0.0], [1.0, 1.0], [0.6, 0.6]])
    np.testing.assert_array_equal(r["status"], [S.IMPROVED, S.REJECTED, S.REJECTED])
    np.testing.assert_array_equal(r["improvement"], [1.5, 0.0, -0.25])
    np.testing.assert_array_equal(a.elite(3)["solution"], sol[3])
    assert a.elite(0)["objective"] == 4.5

    # A row that loses its cell to a better row of the batch is compared with the archive
    # as it was before the call (pyribs' convention): rejected yet positive.
    r = a.add(np.zeros((2, 3)), [6.0, 5.0], [[0.1, 0.1], [0.2, 0.2]])
    np.testing.assert_array_equal(r["status"], [S.IMPROVED, S.REJECTED])
    np.testing.assert_array_equal(r["improvement"], [1.5, 0.5])

    one = a.add_one([7, 8, 9], 2.0, [0.9, 0.1])
    assert one == {"status": S.ADDED, "improvement": 2.0, "cell": 2}
    assert isinstance(one["status"], miqd.InsertStatus)
    one = a.add_one([7, 8, 9], 1.0, [0.9, 0.1])
    assert one["status"] == S.REJECTED and one["improvement"] == -1.0


def test_add_matches_a_sequential_numpy_model():
    rng = np.random.default_rng(3)
    a = miqd.GridArchive([4, 4], solution_dim=2)
    best = {}
    for _ in range(20):
        n = 30
        obj = np.round(rng.normal(size=n), 1)     # rounded: many ties
        desc = rng.uniform(0, 1, size=(n, 2)).astype(np.float32)
        sol = rng.normal(size=(n, 2)).astype(np.float32)
        cells = a.index_of(desc)
        before = dict(best)
        r = a.add(sol, obj, desc)
        np.testing.assert_array_equal(r["cells"], cells)
        expected_status = np.zeros(n, dtype=np.int32)
        for c in np.unique(cells):
            rows = np.flatnonzero(cells == c)
            w = rows[np.argmax(obj[rows])]           # argmax: the first of equal maxima
            if c not in before:
                expected_status[w] = S.ADDED
                best[c] = (obj[w], desc[w], sol[w])
            elif obj[w] > before[c][0]:
                expected_status[w] = S.IMPROVED
                best[c] = (obj[w], desc[w], sol[w])
        np.testing.assert_array_equal(r["status"], expected_status)
        prev = np.array([before[c][0] if c in before else 0.0 for c in cells])
        np.testing.assert_allclose(r["improvement"], obj - prev, rtol=0, atol=0)
    e = a.elites()
    assert sorted(e["cells"]) == sorted(best)
    for c, o, d, s in zip(e["cells"], e["objectives"], e["descriptors"], e["solutions"]):
        assert o == best[c][0]
        np.testing.assert_array_equal(d, best[c][1])
        np.testing.assert_array_equal(s, best[c][2])


def test_descriptors_outside_the_ranges_are_clipped_and_stored_unclipped():
    a = grid2x2(solution_dim=1)
    r = a.add([[1.0]], [1.0], [[-5.0, 7.5]])
    assert r["cells"][0] == 1 and r["status"][0] == S.ADDED
    np.testing.assert_array_equal(a.elite(1)["descriptor"], [-5.0, 7.5])


def test_dtypes_are_converted_as_numpy_converts():
    a = grid2x2(solution_dim=2)
    sol = np.array([[0.1, 1e-40]])                   # float64, stored as float32
    a.add(sol, np.array([3], dtype=np.int64), np.array([[0.2, 0.2]], dtype=np.float64))
    e = a.elites()
    assert e["solutions"].dtype == np.float32 and e["descriptors"].dtype == np.float32
    assert e["objectives"].dtype == np.float64 and e["cells"].dtype == np.int64
    np.testing.assert_array_equal(e["solutions"], sol.astype(np.float32))
    assert e["objectives"][0] == 3.0
    # An empty batch is a valid batch.
    r = a.add(np.zeros((0, 2)), [], np.zeros((0, 2)))
    assert r["status"].shape == (0,) and len(a) == 1


# --- metrics, best, elites, sample ---------------------------------------------------------

def test_qd_score_coverage_and_stats_against_numpy():
    a = filled_archive()
    e = a.elites()
    for offset in (0.0, -3.0, 1.5):
        assert a.qd_score(offset) == pytest.approx(np.sum(e["objectives"] - offset), rel=1e-12)
        assert a.qd_score(offset=offset) == a.stats(offset)["qd_score"]
    assert a.coverage == pytest.approx(len(e["cells"]) / 20)
    assert len(a) == a.num_elites == len(e["cells"]) == len(set(e["cells"].tolist()))
    s = a.stats(-3.0)
    assert s["cells"] == 20 and s["num_elites"] == len(a)
    assert s["max_objective"] == e["objectives"].max()
    assert s["mean_objective"] == pytest.approx(e["objectives"].mean())
    empty = grid2x2()
    assert empty.qd_score(-10) == 0.0 and empty.coverage == 0.0 and empty.empty
    st = empty.stats()
    assert st["max_objective"] == -np.inf and np.isnan(st["mean_objective"])
    assert empty.best() is None


def test_best_elites_and_elite_agree():
    a = filled_archive()
    e = a.elites()
    b = a.best()
    i = int(np.argmax(e["objectives"]))
    assert b["cell"] == e["cells"][i] and b["objective"] == e["objectives"][i]
    np.testing.assert_array_equal(b["solution"], e["solutions"][i])
    for k, c in enumerate(e["cells"]):
        one = a.elite(c)
        assert one["cell"] == c and one["objective"] == e["objectives"][k]
        np.testing.assert_array_equal(one["descriptor"], e["descriptors"][k])
        # Each elite sits in the cell of its own descriptor.
        assert a.index_of_single(one["descriptor"]) == c
    occupied = set(e["cells"].tolist())
    assert all(a.elite(c) is None for c in range(a.cells) if c not in occupied)


def test_returned_arrays_are_copies():
    a = filled_archive()
    e = a.elites()
    kept = {k: v.copy() for k, v in e.items()}
    e["objectives"][:] = 1e9                         # writable, and not the archive's memory
    e["solutions"][:] = 0
    np.testing.assert_array_equal(a.elites()["objectives"], kept["objectives"])
    np.testing.assert_array_equal(a.elites()["solutions"], kept["solutions"])
    # A later add does not reach into arrays taken before it.
    earlier = a.elites()
    r = a.add(np.full((1, 3), 5.0), [1e6], [[0.0, 5.0]])
    assert r["status"][0] != S.REJECTED and a.best()["objective"] == 1e6
    for k in kept:
        np.testing.assert_array_equal(earlier[k], kept[k])


def test_sample_is_the_cpp_draw_and_only_occupied_cells():
    a = filled_archive()
    order = a.occupied_cells                        # first-fill order: what sample() draws from
    assert sorted(order.tolist()) == a.elites()["cells"].tolist()
    for seed in (0, 1, 2**64 - 1, 123456789):
        got = a.sample(50, seed)
        rng = PyRng(seed)
        np.testing.assert_array_equal(got, [order[rng.uniform_int(len(order))] for _ in range(50)])
        np.testing.assert_array_equal(got, a.sample(50, seed))
        assert set(got.tolist()) <= set(order.tolist())
    assert not np.array_equal(a.sample(50, 0), a.sample(50, 1))
    s = a.sample_elites(7, 4)
    np.testing.assert_array_equal(s["cells"], a.sample(7, 4))
    e = a.elites()
    rows = [int(np.flatnonzero(e["cells"] == c)[0]) for c in s["cells"]]
    np.testing.assert_array_equal(s["solutions"], e["solutions"][rows])
    np.testing.assert_array_equal(s["objectives"], e["objectives"][rows])
    assert a.sample(0, 0).shape == (0,)
    with pytest.raises(RuntimeError, match="empty"):
        grid2x2().sample(1, 0)


def test_nearest_and_clear():
    a = grid2x2(solution_dim=1)
    a.add([[0], [1], [2]], [1, 1, 1], [[0.1, 0.1], [0.9, 0.9], [0.6, 0.1]])
    np.testing.assert_array_equal(a.nearest([0.7, 0.2], 2), [2, 0])
    assert len(a.nearest([0.5, 0.5], 10)) == 3
    a.clear()
    assert len(a) == 0 and a.coverage == 0.0 and a.cells == 4
    assert a.add([[0]], [-5], [[0.1, 0.1]])["status"][0] == S.ADDED


def test_concurrent_adds_from_threads_equal_sequential_adds():
    rng = np.random.default_rng(4)
    batches = []
    objectives = rng.permutation(4 * 40 * 64).astype(np.float64)  # distinct: no ties
    for b in range(4 * 40):
        batches.append((rng.normal(size=(64, 2)), objectives[b * 64:(b + 1) * 64],
                        rng.uniform(0, 1, size=(64, 2))))
    sequential = miqd.GridArchive([16, 16], solution_dim=2)
    for batch in batches:
        sequential.add(*batch)
    shared = miqd.GridArchive([16, 16], solution_dim=2)
    threads = [threading.Thread(target=lambda k=k: [shared.add(*b) for b in batches[k::4]]) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()

    def by_cell(archive):
        e = archive.elites()
        o = np.argsort(e["cells"])
        return {k: v[o] for k, v in e.items()}

    x, y = by_cell(sequential), by_cell(shared)
    for k in x:
        np.testing.assert_array_equal(x[k], y[k])


# --- bad input ---------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    ((np.ones((3, 2)), [1, 2, 3], np.zeros((3, 2))), r"add: solutions must have shape \(n, 3\), got \(3, 2\)"),
    ((np.ones(3), [1], np.zeros((1, 2))), r"add: solutions must have shape \(n, 3\), got \(3,\)"),
    ((np.ones((3, 3)), [1, 2], np.zeros((3, 2))), r"add: objectives must have shape \(3,\), got \(2,\)"),
    ((np.ones((3, 3)), np.ones((3, 1)), np.zeros((3, 2))), r"add: objectives must have shape"),
    ((np.ones((3, 3)), [1, 2, 3], np.zeros((3, 3))), r"add: descriptors must have shape \(3, 2\), got \(3, 3\)"),
    ((np.ones((3, 3)), [1, 2, 3], np.zeros((2, 2))), r"add: descriptors must have shape \(3, 2\), got \(2, 2\)"),
    ((np.ones((3, 3)), [1, 2, np.nan], np.zeros((3, 2))), r"add: objectives\[2\] is nan"),
    ((np.ones((3, 3)), [1, -np.inf, 2], np.zeros((3, 2))), r"add: objectives\[1\] is -inf"),
    ((np.ones((3, 3)), [1, 2, 3], [[0, 0], [0, 0], [0, np.nan]]), r"add: descriptors\[2, 1\] is nan"),
    ((np.ones((3, 3)), [1, 2, 3], [[0, 0], [np.inf, 0], [0, 0]]), r"add: descriptors\[1, 0\] is inf"),
    ((np.ones((1, 3)), [1], [[0, 1e300]]), r"add: descriptors\[0, 1\] is inf \(as float32\)"),
    ((np.ones((1, 3)), ["x"], [[0, 0]]), r"add: objectives: expected an array of numbers"),
])
@pytest.mark.filterwarnings("ignore:overflow encountered in cast")  # 1e300 as float32, on purpose
def test_bad_batches_are_refused_and_leave_the_archive_unchanged(args, message):
    a = miqd.GridArchive([2, 2], solution_dim=3)
    a.add(np.ones((2, 3)), [1.0, 2.0], [[0.1, 0.1], [0.9, 0.9]])
    before = snapshot(a)
    with pytest.raises(ValueError, match=message):
        a.add(*args)
    assert_same(snapshot(a), before)


def test_bad_add_one_names_its_arguments():
    a = grid2x2()
    a.add_one([1, 2, 3], 1.0, [0.2, 0.2])
    before = snapshot(a)
    for args, message in [
        (([1, 2], 5.0, [0.2, 0.2]), r"add_one: solution must have shape \(3,\)"),
        (([1, 2, 3], [5.0, 1.0], [0.2, 0.2]), r"add_one: objective must have shape \(\)"),
        (([1, 2, 3], 5.0, [0.2]), r"add_one: descriptor must have shape \(2,\)"),
        (([1, 2, 3], float("nan"), [0.2, 0.2]), r"add_one: objective is nan"),
        (([1, 2, 3], 5.0, [0.2, float("inf")]), r"add_one: descriptor\[1\] is inf"),
    ]:
        with pytest.raises(ValueError, match=message):
            a.add_one(*args)
    assert_same(snapshot(a), before)


@pytest.mark.parametrize("make, message", [
    (lambda: miqd.GridArchive([], solution_dim=1), "GridArchive: cells is empty"),
    (lambda: miqd.GridArchive([2, 0], solution_dim=1), r"GridArchive: cells\[1\] must be at least 1, got 0"),
    (lambda: miqd.GridArchive([2, -3], solution_dim=1), r"GridArchive: cells\[1\] must be at least 1"),
    (lambda: miqd.GridArchive([2.5], solution_dim=1), r"GridArchive: cells\[0\] must be an integer"),
    (lambda: miqd.GridArchive(32, solution_dim=1), "GridArchive: cells must be a sequence"),
    (lambda: miqd.GridArchive([2, 2], [], solution_dim=1), r"GridArchive: ranges must have shape \(n, 2\)"),
    (lambda: miqd.GridArchive([2, 2], [(0, 1)], solution_dim=1), "GridArchive: ranges has 1 .* for 2 descriptor"),
    (lambda: miqd.GridArchive([2], [(1, 1)], solution_dim=1), r"GridArchive: ranges\[0\] is \(1, 1\)"),
    (lambda: miqd.GridArchive([2], [(0, np.inf)], solution_dim=1), r"GridArchive: ranges\[0\] is \(0, inf\)"),
    (lambda: miqd.GridArchive([2], [(0, 1, 2)], solution_dim=1), "GridArchive: ranges must have shape"),
    (lambda: miqd.GridArchive([2], solution_dim=0), "GridArchive: solution_dim must be at least 1"),
    (lambda: miqd.GridArchive([2**20, 2**20], solution_dim=1), "more than 2\\^32 cells"),
    (lambda: miqd.CvtArchive(0, solution_dim=1), "CvtArchive: cells must be at least 1"),
    (lambda: miqd.CvtArchive(10, solution_dim=1, samples=5), r"CvtArchive: samples \(5\) must be at least cells \(10\)"),
    (lambda: miqd.CvtArchive(10, [], solution_dim=1), "CvtArchive: ranges"),
    (lambda: miqd.CvtArchive(10, [(0, 1), (2, 1)], solution_dim=1), r"CvtArchive: ranges\[1\] is \(2, 1\)"),
    (lambda: miqd.CvtArchive(10, [(0, 1)], solution_dim=1, descriptor_dim=2), "CvtArchive: ranges has 1"),
    (lambda: miqd.CvtArchive(10, solution_dim=1, descriptor_dim=0), "CvtArchive: descriptor_dim must be at least 1"),
    (lambda: miqd.CvtArchive(10, solution_dim=1, seed=-1), r"CvtArchive: seed must be in \[0, 2\*\*64\)"),
])
def test_bad_constructor_arguments_name_the_argument(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bad_queries_name_the_argument():
    a = filled_archive()
    with pytest.raises(ValueError, match=r"elite: cell is 20, out of range \[0, 20\)"):
        a.elite(20)
    with pytest.raises(ValueError, match="elite: cell is -1"):
        a.elite(-1)
    with pytest.raises(ValueError, match=r"index_of: descriptors\[1, 0\] is nan"):
        a.index_of([[0, 0], [np.nan, 0]])
    with pytest.raises(ValueError, match=r"index_of: descriptors must have shape \(n, 2\)"):
        a.index_of([0.0, 0.0])
    with pytest.raises(ValueError, match="sample: n must be at least 0"):
        a.sample(-1, 0)
    with pytest.raises(ValueError, match="sample: seed must be in"):
        a.sample(1, -5)
    with pytest.raises(ValueError, match="qd_score: offset must be finite"):
        a.qd_score(np.nan)
    with pytest.raises(ValueError, match=r"nearest: descriptor\[0\] is inf"):
        a.nearest([np.inf, 0.0])


# --- files -------------------------------------------------------------------------------

def test_save_load_round_trip(tmp_path):
    a = filled_archive()
    path = tmp_path / "grid.bin"
    a.save(path)
    assert not (tmp_path / "grid.bin.tmp").exists()
    b = miqd.GridArchive([4, 5], [(-1, 1), (0, 10)], solution_dim=3)
    b.load(path)
    assert_same(snapshot(b), snapshot(a))
    np.testing.assert_array_equal(b.occupied_cells, a.occupied_cells)  # the order is stored too
    np.testing.assert_array_equal(b.sample(20, 3), a.sample(20, 3))
    c = miqd.GridArchive.from_file(str(path))
    assert c.shape == (4, 5) and c.solution_dim == 3
    np.testing.assert_array_equal(c.ranges, a.ranges)
    assert_same(snapshot(c), snapshot(a))

    cvt = miqd.CvtArchive(16, [(0, 1), (0, 2)], solution_dim=2, samples=400, seed=1)
    rng = np.random.default_rng(5)
    cvt.add(rng.normal(size=(50, 2)), rng.normal(size=50), rng.uniform(0, 2, size=(50, 2)))
    cvt.save(tmp_path / "cvt.bin")
    back = miqd.CvtArchive.from_file(tmp_path / "cvt.bin")
    np.testing.assert_array_equal(back.centroids, cvt.centroids)
    assert_same(snapshot(back), snapshot(cvt))
    other = miqd.CvtArchive(16, [(0, 1), (0, 2)], solution_dim=2, samples=400, seed=1)
    other.load(tmp_path / "cvt.bin")
    assert_same(snapshot(other), snapshot(cvt))


def test_bad_files_raise_and_leave_the_archive_unchanged(tmp_path):
    a = filled_archive()
    path = tmp_path / "a.bin"
    a.save(path)
    data = path.read_bytes()
    target = filled_archive(seed=7)
    before = snapshot(target)

    (tmp_path / "cut.bin").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError):
        target.load(tmp_path / "cut.bin")
    assert_same(snapshot(target), before)

    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF
    (tmp_path / "flip.bin").write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match="(?i)crc|checksum"):
        target.load(tmp_path / "flip.bin")
    assert_same(snapshot(target), before)

    (tmp_path / "empty.bin").write_bytes(b"")
    with pytest.raises(ValueError):
        target.load(tmp_path / "empty.bin")
    with pytest.raises(ValueError):
        miqd.GridArchive.from_file(tmp_path / "cut.bin")

    # A valid archive of another shape or kind.
    with pytest.raises(ValueError, match="archive load"):
        miqd.GridArchive([4, 4], [(-1, 1), (0, 10)], solution_dim=3).load(path)
    with pytest.raises(ValueError, match="kind"):
        miqd.CvtArchive(20, [(-1, 1), (0, 10)], solution_dim=3, samples=100).load(path)
    assert_same(snapshot(target), before)

    with pytest.raises(FileNotFoundError):
        target.load(tmp_path / "missing.bin")
    with pytest.raises(OSError):
        a.save(tmp_path / "no-such-folder" / "a.bin")


def test_docstrings_and_repr():
    for cls in (miqd.GridArchive, miqd.CvtArchive):
        assert "Parameters" in cls.__doc__
        for name in ("add", "add_one", "elites", "sample", "qd_score", "save", "load", "index_of"):
            assert len(getattr(cls, name).__doc__) > 100, name
    assert "ADDED = 1" in miqd.InsertStatus.__doc__
    assert repr(grid2x2()) == "<miqd.GridArchive cells=[2, 2] ranges=[(0, 1), (0, 1)] solution_dim=3 num_elites=0>"
    assert [int(s) for s in miqd.InsertStatus] == [0, 1, 2]
