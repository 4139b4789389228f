"""`model.solver = "quadrature"` (MODEL.md section 8) against the specification.

The expected values come from the closed forms of section 8, momentum balances and the
independent event-based reference (`dsm_reference/sharp.py`), never from earlier outputs.
"""

import dataclasses
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import dsm_jax
from dsm_reference.sharp import closed_form_uniform, crush_stop, sharp_simulate
from tests.helpers import K6_VELOCITY, SUB_BURST_LOAD, case_from_model, max_rel_error, substitute_model

CF_L, CF_MASS, CF_PC, CF_V = 0.1, 0.05, 500.0, 60.0
CF_MU = CF_MASS / CF_L
PRESETS = ("substitute_rigid_k6", "quadcopter_0deg_rigid", "quadcopter_45deg_rigid")


def quadrature(model, **changes):
    return dataclasses.replace(model, solver="quadrature", **changes)


@pytest.fixture(scope="module")
def solve():
    return eqx.filter_jit(dsm_jax.solve)


@pytest.fixture(scope="module")
def uniform_run(solve):
    """Uniform `mu`, constant `P_c`, no components, sharp: the closed form of section 8."""
    proj = dsm_jax.make_projectile(CF_L, segments=[dsm_jax.Segment(0.0, CF_L, CF_MASS, CF_PC)])
    model = dsm_jax.DroneStrikeModel(proj, dsm_jax.RigidTarget(), smoothing=0.0, solver="quadrature")
    s_star = crush_stop(CF_MU, CF_PC, CF_L, CF_V)
    t_star = quad(lambda x: 1.0 / closed_form_uniform(CF_MU, CF_PC, CF_L, CF_V, x), 0.0, s_star, limit=200)[0]
    ts = np.linspace(0.0, 1.25 * t_star, 2001)
    return ts, solve(model, jnp.asarray(CF_V), ts), s_star, t_star


def test_uniform_closed_form(uniform_run):
    """v^2 = v_i^2 - (2 P_c/mu) ln(L/(L - s)), t(s) = int ds/v, the stop at s* and P = P_c + mu v^2."""
    ts, sol, s_star, t_star = uniform_run
    s, v, force = (np.asarray(x) for x in (sol.crushed_length, sol.relative_velocity, sol.force))
    before = ts < 0.98 * t_star
    np.testing.assert_allclose(
        v[before], closed_form_uniform(CF_MU, CF_PC, CF_L, CF_V, s[before]), atol=1e-6 * CF_V
    )
    for k in np.flatnonzero(before)[::200][1:]:
        t_k = quad(lambda x: 1.0 / closed_form_uniform(CF_MU, CF_PC, CF_L, CF_V, x), 0.0, s[k], limit=200)[0]
        assert ts[k] == pytest.approx(t_k, rel=1e-6)
    np.testing.assert_allclose(force[before], CF_PC + CF_MU * v[before] ** 2, rtol=1e-9)
    after = ts > t_star
    np.testing.assert_allclose(s[after], s_star, rtol=1e-9)
    assert np.all(force[after] == 0.0) and np.all(v[after] == 0.0)
    assert float(sol.crush_end_time) == pytest.approx(ts[np.argmax(ts >= t_star)])


def test_uniform_impulse_is_momentum(uniform_run):
    """The AIM load is -d(m v)/dt with m = mu (L - s): the whole impulse is M v_i."""
    _, sol, _, _ = uniform_run
    assert float(sol.impulse) == pytest.approx(CF_MASS * CF_V, rel=1e-8)


def test_impulse_with_pulses_is_momentum(solve):
    """Stopped rear part: impulse = M v_i + sum_i e_i m_i V_i (derived in test_physics)."""
    model = quadrature(substitute_model(), smoothing=0.0)
    ts = np.linspace(0.0, 1.6e-3, 3201)
    sol = solve(model, jnp.asarray(K6_VELOCITY), ts)
    assert np.all(np.asarray(sol.reached)) and float(sol.crush_end_time) < ts[-1]
    comp = model.projectile.components
    e, m_i, V = (np.asarray(x) for x in (comp.restitution(), comp.mass, sol.contact_velocity))
    expected = float(model.projectile.total_mass) * K6_VELOCITY + np.sum(e * m_i * V)
    assert float(sol.impulse) == pytest.approx(expected, rel=1e-7)
    dt = ts[1] - ts[0]
    assert (
        abs(np.trapezoid(np.asarray(sol.force), ts) - expected) <= 0.5 * SUB_BURST_LOAD * dt + 1e-4 * expected
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESETS)
def test_presets_match_sharp_reference(solve, name):
    """Sharp (smoothing 0): the force within 2e-5 of the reference's peak (measured <= 6.4e-6),
    the contact times within 1e-9 s, the contact velocities within 1e-6 relative; at the
    default smoothing within 1 % of peak (the crush end smoothed in time). On an evenly spaced
    grid (`uniform`, the coarse-grid interpolation) and on the general path."""
    scenario = dsm_jax.preset(name)
    model = quadrature(scenario.model)
    sharp = dataclasses.replace(model, smoothing=jnp.zeros_like(model.smoothing))
    ts = np.linspace(0.0, float(dsm_jax.time_grid(scenario)[-1]), 2001)
    case = case_from_model(scenario.model)
    for v in (40.0, 85.0, 150.0):
        ref = sharp_simulate(case, v, ts, rtol=1e-10)
        sol = solve(sharp, jnp.asarray(v), ts)
        assert max_rel_error(sol.force, ref["force"]) < 2e-5
        even = dsm_jax.solve(sharp, jnp.asarray(v), ts, uniform=True)
        assert max_rel_error(even.force, ref["force"]) < 2e-5
        t0, V = np.asarray(ref["t0"]), np.asarray(ref["V"])
        np.testing.assert_array_equal(np.asarray(sol.reached), np.isfinite(t0))
        np.testing.assert_allclose(np.asarray(sol.contact_time), t0, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.asarray(sol.contact_velocity), V, rtol=1e-6)
        if np.isfinite(ref["t_crush_end"]):
            dt = ts[1] - ts[0]
            assert abs(float(sol.crush_end_time) - ref["t_crush_end"]) <= dt
        assert max_rel_error(solve(model, jnp.asarray(v), ts).force, ref["force"]) < 1e-2


def test_constant_relative_velocity(solve):
    """`relative_velocity = "constant"`: s = v_i t, t0_i = (a_i - dplas_i)/v_i, V_i = v_i."""
    model = quadrature(substitute_model(relative_velocity="constant"), smoothing=0.0)
    ts = np.linspace(0.0, 1.6e-3, 3201)
    sol = solve(model, jnp.asarray(K6_VELOCITY), ts)
    thresholds = np.asarray(model.contact_thresholds())
    np.testing.assert_allclose(np.asarray(sol.contact_time), thresholds / K6_VELOCITY, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(sol.contact_velocity), K6_VELOCITY, rtol=1e-12)
    crushing = ts < float(model.projectile.length) / K6_VELOCITY
    np.testing.assert_allclose(
        np.asarray(sol.crushed_length)[crushing], K6_VELOCITY * ts[crushing], rtol=1e-9
    )


@pytest.mark.slow
def test_same_as_dopri5_at_the_defaults(solve):
    """The two solvers integrate one model: at the default smoothing and tolerances their curves,
    contact times and impulses agree to what the smoothing of the mass steps moves."""
    model = substitute_model()
    ts = np.linspace(0.0, 1.6e-3, 3201)
    for v in (85.0, 120.0):
        ode, quad_ = solve(model, jnp.asarray(v), ts), solve(quadrature(model), jnp.asarray(v), ts)
        assert max_rel_error(quad_.force, ode.force) < 5e-3
        np.testing.assert_allclose(np.asarray(quad_.contact_time), np.asarray(ode.contact_time), atol=1e-7)
        assert float(quad_.impulse) == pytest.approx(float(ode.impulse), rel=1e-4)


FIELDS = {
    "x_plas": lambda m: m.x_plas,
    "burst_scale": lambda m: m.projectile.structure.burst_scale,
    "stiffness": lambda m: m.projectile.components.stiffness,
}


@pytest.mark.slow
@pytest.mark.parametrize("field", sorted(FIELDS))
def test_gradients_match_central_differences(field):
    """d(peak force, impulse, second contact time)/d(input), exact against central differences
    of the physical quantities (each a solve of its own)."""
    model = quadrature(substitute_model())
    ts = jnp.linspace(0.0, 1.6e-3, 2001)
    where = FIELDS[field]
    base = where(model)
    direction = jnp.zeros_like(base).at[..., -1].set(1.0) if jnp.ndim(base) else jnp.ones_like(base)
    scale = float(jnp.max(jnp.abs(base))) if float(jnp.max(jnp.abs(base))) > 0 else 1.0

    def quantities(x):
        m = eqx.tree_at(where, model, base + x * scale * direction)
        sol = dsm_jax.solve(m, jnp.asarray(101.0), ts, uniform=True)
        return jnp.stack([sol.peak_force, sol.impulse, sol.contact_time[1] * 1e3])

    f = jax.jit(quantities)
    exact = np.asarray(jax.jit(jax.jacfwd(quantities))(0.0))
    h = 1e-4
    numeric = (np.asarray(f(h)) - np.asarray(f(-h))) / (2 * h)
    value = np.abs(np.asarray(f(0.0)))
    for k in range(exact.size):
        assert exact[k] == pytest.approx(numeric[k], rel=2e-4, abs=1e-6 * value[k])
    assert np.any(np.abs(exact) > 0)


@pytest.mark.slow
def test_velocity_gradient_and_vmap():
    """`vmap` over velocities equals one solve per velocity, and d(peak)/dv_i matches central
    differences."""
    model = quadrature(substitute_model())
    ts = jnp.linspace(0.0, 1.6e-3, 2001)
    vs = jnp.asarray([60.0, 101.0, 140.0])
    batch = jax.jit(jax.vmap(lambda v: dsm_jax.solve(model, v, ts).force))(vs)
    single = jax.jit(lambda v: dsm_jax.solve(model, v, ts).force)
    for k, v in enumerate(vs):
        one = np.asarray(single(v))
        np.testing.assert_allclose(np.asarray(batch[k]), one, rtol=0, atol=1e-9 * one.max())
    peak = jax.jit(lambda v: dsm_jax.solve(model, v, ts).peak_force)
    exact = float(jax.grad(peak)(101.0))
    numeric = (float(peak(101.01)) - float(peak(100.99))) / 0.02
    assert exact == pytest.approx(numeric, rel=1e-4)


def test_bad_inputs_name_the_rule():
    with pytest.raises(dsm_jax.ConfigError, match=r"model.solver = 'rk4'"):
        substitute_model(solver="rk4")
    with pytest.raises(dsm_jax.ConfigError, match=r"only for a soft impact"):
        substitute_model(target="deformable", solver="quadrature")
    law = dsm_jax.preset("substitute_rigid_k6_elastic_plastic").model
    with pytest.raises(dsm_jax.ConfigError, match=r"needs half-sine components"):
        quadrature(law)


def test_input_file_key(tmp_path):
    """`[model] solver = "quadrature"` in an input file, and a bad value in the file's terms."""
    text = (Path(dsm_jax.__file__).parent / "presets" / "substitute_rigid_k6.toml").read_text()
    good = tmp_path / "q.toml"
    good.write_text(text.replace("[model]", '[model]\nsolver = "quadrature"', 1))
    assert dsm_jax.load_config(good).model.solver == "quadrature"
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[model]", '[model]\nsolver = "euler"', 1))
    with pytest.raises(dsm_jax.ConfigError, match=r"model.solver = 'euler'"):
        dsm_jax.load_config(bad)


def test_cli_predict(tmp_path, capsys):
    """`dsm-jax predict` on a file with `solver = "quadrature"`: the curve, in its units; the
    same key with a deformable target: exit 2 and the rule, before any solve."""
    from dsm_jax._cli.main import main

    text = (Path(dsm_jax.__file__).parent / "presets" / "substitute_rigid_k6.toml").read_text()
    good = tmp_path / "q.toml"
    good.write_text(text.replace("[model]", '[model]\nsolver = "quadrature"', 1))
    out = tmp_path / "q.csv"
    assert main(["predict", str(good), "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0]
    assert "force_N" in header
    plate = (Path(dsm_jax.__file__).parent / "presets" / "substitute_plate_k10.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(plate.replace("[model]", '[model]\nsolver = "quadrature"', 1))
    assert main(["predict", str(bad), "--out", str(tmp_path / "bad.csv")]) == 2
    assert "only for a soft impact" in capsys.readouterr().err
    assert not (tmp_path / "bad.csv").exists()


@pytest.mark.slow
def test_float32(solve):
    """`dsm_jax.astype(model, float32)`: within 1 % of the float64 peak, contact times within
    1e-3 t_f (the documented float32 path)."""
    model = quadrature(substitute_model())
    ts = np.linspace(0.0, 1.6e-3, 3201)
    ref = solve(model, jnp.asarray(K6_VELOCITY), ts)
    m32 = dsm_jax.astype(model, jnp.float32)
    sol = solve(m32, jnp.asarray(K6_VELOCITY, dtype=jnp.float32), jnp.asarray(ts, dtype=jnp.float32))
    assert sol.force.dtype == jnp.float32
    force = np.asarray(sol.force, dtype=float)
    assert np.all(np.isfinite(force)) and max_rel_error(force, ref.force) < 0.01
    tf = float(model.projectile.components.duration[0])
    np.testing.assert_allclose(
        np.asarray(sol.contact_time, dtype=float), np.asarray(ref.contact_time), rtol=0, atol=1e-3 * tf
    )
