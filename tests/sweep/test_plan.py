"""The plan: distinct solves (never per grid point), chunks, shards, requested variables."""

import numpy as np
import pytest

from granflow_cli.model.status import Status
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.kinds import kind
from granflow_cli.sweep.kinds.chunks import MAX_CHUNK_POINTS, auto_chunk_size
from granflow_cli.sweep.plan import make_plan, parse_shard, unit_inputs, unit_key


def point_chunk_inputs(plan, index):
    return unit_inputs(plan, "points", index)


def point_chunk_key(inputs):
    return unit_key(kind("points"), inputs)


def bvp_key_at(plan, theta_index):
    """Cache key of the numerical phi solve at one inclination (no l axis)."""
    index = [start for start, _ in plan.ranges["phi_bvp"]].index(theta_index)
    return unit_key(kind("phi_bvp"), unit_inputs(plan, "phi_bvp", index))

THETA = """
[sweep]
theta = [15.0, 20.0, 25.0, 30.0]
eta = [3.0, 7.3, 9.0]
ratio = {start = -0.1, stop = -100.0, num = 7, spacing = "log"}
[grid]
n_y = 51
"""


def test_phi_solves_are_one_per_distinct_theta_never_per_grid_point():
    plan = make_plan(parse_config(THETA + "[phi_bvp]\n"))
    assert plan.n_points == 4 * 3 * 7
    assert plan.kind("closures").dims(plan) == ("theta",) and len(plan.first.values) == 4
    # theta 15 has no compressible solution (phi_bar >= phi_max): not solved at all
    assert plan.ranges["phi_bvp"] == ((1, 2), (2, 3), (3, 4))  # one task per solve
    # C per (y_m, eta, ratio) with a valid y_m: 3 valid thetas x 3 eta x 7 ratios
    assert plan.n_c_solves == 3 * 3 * 7


def test_first_axis_status_flags_theta_15():
    plan = make_plan(parse_config(THETA))
    assert plan.first.status.tolist() == [Status.NO_COMPRESSIBLE_SOLUTION] + [Status.VALID] * 3
    assert plan.first.y_m[0] >= 1.0 and np.all((plan.first.y_m[1:] > 0) & (plan.first.y_m[1:] < 1))


def test_chunks_tile_the_point_space_contiguously():
    plan = make_plan(parse_config(THETA + "[compute]\nchunk_size = 10\n"))
    starts = [a for a, _ in plan.chunks]
    stops = [b for _, b in plan.chunks]
    assert starts[0] == 0 and stops[-1] == plan.n_points
    assert starts[1:] == stops[:-1] and all(b - a <= 10 for a, b in plan.chunks)
    assert len(plan.chunks) == -(-plan.n_points // 10)


def test_chunk_inputs_follow_c_order_of_the_axes():
    config = parse_config(THETA + "[compute]\nchunk_size = 10\n")
    plan = make_plan(config)
    inputs = point_chunk_inputs(plan, 2)  # flat points 20..29
    flat = np.arange(20, 30)
    i_theta, i_eta, i_ratio = np.unravel_index(flat, (4, 3, 7))
    np.testing.assert_array_equal(inputs["y_m"], plan.first.y_m[i_theta])
    np.testing.assert_array_equal(inputs["eta"], np.array(config.eta.values)[i_eta])
    np.testing.assert_array_equal(inputs["ratio"], np.array(config.ratio.values)[i_ratio])
    np.testing.assert_array_equal(inputs["status"], plan.first.status[i_theta])


def test_only_requested_variables_are_planned():
    plan = make_plan(parse_config(THETA + '[output]\nvariables = ["C"]\n'))
    assert [v.name for v in plan.schema.variables] == ["C", "status"]
    assert not plan.computes_u and "phi_bvp" not in plan.ranges
    assert "y" not in plan.schema.dims  # no profile requested: no y axis
    phi_only = make_plan(parse_config('[sweep]\ntheta = [20.0, 25.0]\n[phi_bvp]\n'
                                      '[output]\nvariables = ["phi_bvp"]\n'))
    assert phi_only.n_points == 0 and phi_only.chunks == () and phi_only.n_bvp_solves == 2
    assert [v.name for v in phi_only.schema.variables] == ["phi_bvp", "phi_bvp_status"]


def test_y_m_axis_plans_no_closures():
    plan = make_plan(parse_config("[sweep]\ny_m = [0.9, 0.93]\neta = 7.3\nratio = [-1.0, -10.0]\n"))
    assert "closures" not in {k.key for k in plan.kinds} and plan.n_bvp_solves == 0 and plan.n_c_solves == 4
    assert plan.point_dims == ("y_m", "eta", "ratio")


def test_eta_from_material_makes_theta_ratio_points():
    plan = make_plan(parse_config("[sweep]\ntheta = [20.0, 30.0]\nratio = [-1.0, -10.0]\n"
                                  "[material]\nmu_s = 0.38\nl = 0.01\nalpha = 1e-9\n"))
    assert plan.point_dims == ("theta", "ratio") and plan.first.eta.shape == (2,)
    assert plan.schema.variable("eta").dims == ("theta",)


def test_output_size_estimate():
    plan = make_plan(parse_config(THETA))
    n_points, n_y = 84, 51
    profile_bytes = n_points * n_y * 8 + 4 * n_y * 8  # u, phi (u_normalized on request)
    assert plan.output_bytes >= profile_bytes
    assert plan.output_bytes < profile_bytes + 10_000


def test_auto_chunk_size_depends_on_the_sweep_not_the_workers():
    a = make_plan(parse_config(THETA + "[compute]\nworkers = 1\n"))
    b = make_plan(parse_config(THETA + "[compute]\nworkers = 8\n"))
    assert a.chunks == b.chunks and a.sweep_hash == b.sweep_hash
    # TASK_BYTES of results: 8 MiB // (64 + 2 * 8 * 201) bytes per point
    assert auto_chunk_size(201, True) == (8 << 20) // 3280 == 2557
    assert auto_chunk_size(201, False) == MAX_CHUNK_POINTS  # 64 bytes per point: capped
    assert auto_chunk_size(100_001, True) == (16 << 20) // (64 + 16 * 100_001)  # memory cap


def test_shards_are_disjoint_and_complete():
    config = parse_config(THETA + "[compute]\nchunk_size = 8\n[phi_bvp]\n")
    full = make_plan(config)
    parts = [make_plan(config, shard=(k, 3)) for k in (1, 2, 3)]
    chunks = sorted(i for p in parts for i in p.own["points"])
    assert chunks == list(full.own["points"])
    solves = [i for p in parts for i in p.own["phi_bvp"]]
    assert sorted(solves) == list(full.own["phi_bvp"])
    assert parse_shard("2/3") == (2, 3)
    for bad in ("0/3", "4/3", "a/b", "3"):
        with pytest.raises(ValueError):
            parse_shard(bad)


def test_cache_keys_change_only_with_the_inputs():
    base = make_plan(parse_config(THETA + "[compute]\nchunk_size = 21\n"))
    # another velocity scale changes u at every point: every key changes
    changed = make_plan(parse_config(THETA + "[compute]\nchunk_size = 21\n"
                                     "[velocity]\ngamma_s_prime = -2.0\n"))
    keys = [point_chunk_key(point_chunk_inputs(base, i)) for i in range(len(base.chunks))]
    assert len(set(keys)) == len(keys)
    assert keys == [point_chunk_key(point_chunk_inputs(base, i)) for i in range(len(base.chunks))]
    assert all(point_chunk_key(point_chunk_inputs(changed, i)) != k for i, k in enumerate(keys))
    # a new theta appended at the end leaves the chunks of the old thetas as they were
    more = make_plan(parse_config(THETA.replace("30.0]", "30.0, 32.0]")
                                  + "[compute]\nchunk_size = 21\n"))
    assert [point_chunk_key(point_chunk_inputs(more, i)) for i in range(len(keys))] == keys
    # the numerical phi key depends on its settings, not on the C/u part
    bvp = make_plan(parse_config(THETA + "[phi_bvp]\n"))
    tighter = make_plan(parse_config(THETA + "[phi_bvp]\ntol = 1e-8\n"))
    assert bvp_key_at(bvp, 2) != bvp_key_at(tighter, 2)
    other_ratio = make_plan(parse_config(THETA.replace("-100.0", "-50.0") + "[phi_bvp]\n"))
    assert bvp_key_at(bvp, 2) == bvp_key_at(other_ratio, 2)


def _chunks_touched(start, stop, point_shape, chunk):
    """{storage chunk index: number of points of [start, stop) in it}."""
    index = np.unravel_index(np.arange(start, stop), point_shape)
    blocks = np.stack([i // c for i, c in zip(index, chunk)], axis=1)
    keys, counts = np.unique(blocks, axis=0, return_counts=True)
    return {tuple(k): int(n) for k, n in zip(keys, counts)}


@pytest.mark.parametrize("axes, chunk_size", [
    # configs/large.toml's axes (40 x 30 x 100, n_y = 201), automatic chunk size
    ('theta = {start = 20.0, stop = 32.0, num = 40}\neta = {start = 2.0, stop = 10.0, '
     'num = 30}\nratio = {start = -0.1, stop = -1000.0, num = 100, spacing = "log"}', None),
    # the memory benchmark's 1e5-point axes
    ('theta = {start = 20.0, stop = 32.0, num = 100}\neta = {start = 2.0, stop = 10.0, '
     'num = 10}\nratio = {start = -0.1, stop = -1000.0, num = 100, spacing = "log"}', None),
    # a chunk size given in [compute] that a chunk shape can divide
    ('theta = [22.0, 24.0, 26.0, 28.0]\neta = {start = 3.0, stop = 9.0, num = 9}\n'
     'ratio = {start = -0.1, stop = -1000.0, num = 100, spacing = "log"}', 300),
])
def test_every_task_writes_whole_storage_chunks(axes, chunk_size):
    """No compressed chunk is shared by two tasks (it would be read back and recompressed)."""
    text = f"[sweep]\n{axes}\n[grid]\nn_y = 201\n"
    if chunk_size:
        text += f"[compute]\nchunk_size = {chunk_size}\n"
    plan = make_plan(parse_config(text))
    spec = plan.schema.variable("u")
    assert spec.chunks is not None and spec.chunks[-1] == 201
    point_chunk = spec.chunks[:-1]
    assert plan.schema.variable("C").chunks == point_chunk
    per_chunk = int(np.prod(point_chunk))
    assert per_chunk * 201 * 8 <= 1 << 20  # at most 1 MiB per chunk of u
    if chunk_size:
        assert plan.chunk_size == chunk_size
    assert plan.chunk_size % per_chunk == 0
    for start, stop in plan.chunks:
        touched = _chunks_touched(start, stop, plan.point_shape, point_chunk)
        # every chunk the task writes, it writes whole
        assert all(n == per_chunk for n in touched.values()), (start, stop)


def test_an_unalignable_chunk_size_falls_back_to_default_chunks():
    plan = make_plan(parse_config(THETA + "[compute]\nchunk_size = 5\n"))
    assert plan.chunk_size == 5 and plan.schema.variable("u").chunks is None


def test_flag_variables_have_flag_attributes_and_no_units():
    """CF: a flag variable carries flag_values / flag_meanings, not units."""
    plan = make_plan(parse_config(THETA + "[phi_bvp]\n"))
    attrs = {spec.name: spec.all_attrs() for spec in plan.schema.variables}
    flags = {name for name, a in attrs.items() if "flag_values" in a}
    assert flags == {"closure_status", "phi_bvp_status", "status"}
    for name in flags:
        assert "units" not in attrs[name] and attrs[name]["flag_meanings"], name
    for name in ("phi", "phi_bvp", "C", "u", "p_c_surface"):
        assert attrs[name]["units"] == "1", name
    assert attrs["phi_bvp_wall_time"]["units"] == "s"


def test_the_surface_grid_keeps_its_promise_or_says_it_cannot():
    """spacing = "surface" puts 10 nodes in every surface layer thicker than 1e-8 from
    n_y = 156 on (counted on the grid itself); below, one line says so and names it."""
    from granflow_cli.sweep.plan import output_grid, surface_grid_warning, surface_nodes

    def config(n_y, spacing="surface"):
        return parse_config(f'[sweep]\ntheta = 25.0\n[grid]\nn_y = {n_y}\n'
                            f'spacing = "{spacing}"\n')

    assert [surface_nodes(output_grid(config(n))) for n in (41, 155, 156, 201)] == \
        [3, 9, 10, 12]
    assert surface_grid_warning(config(156)) is None and surface_grid_warning(config(201)) is None
    assert surface_grid_warning(config(41)) == (
        'grid.n_y = 41 is too small for spacing = "surface" to put 10 nodes in every surface '
        "layer: one 1e-08 thick holds 3; n_y >= 156 holds 10")
    assert surface_grid_warning(config(41, "uniform")) is None  # no promise made
