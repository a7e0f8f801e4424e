"""The lattice alone: equilibrium moments, Taylor–Green decay, a uniform translating domain."""

from __future__ import annotations

import numpy as np
import pytest

from shared.sim.lattice import (
    OPPOSITE,
    VELOCITIES,
    WEIGHTS,
    Storage,
    StorageLayout,
    equilibrium,
)


def test_velocity_set_is_d3q27() -> None:
    c = np.asarray(VELOCITIES)
    w = np.asarray(WEIGHTS)
    assert len(c) == 27 and abs(w.sum() - 1) < 1e-12
    # isotropy up to second order: Σ w c_a c_b = cs² δ_ab
    np.testing.assert_allclose(np.einsum("i,ia,ib->ab", w, c, c), np.eye(3) / 3, atol=1e-12)
    assert all(VELOCITIES[OPPOSITE[i]] == tuple(-x for x in VELOCITIES[i]) for i in range(27))


def test_equilibrium_has_the_right_moments() -> None:
    rho, u = 1.07, np.array([0.04, -0.02, 0.03])
    f = equilibrium(np.array(rho), u)
    c = np.asarray(VELOCITIES, float)
    assert f.sum() == pytest.approx(rho)
    np.testing.assert_allclose(f @ c, rho * u, rtol=1e-12)
    second = np.einsum("i,ia,ib->ab", f, c, c)
    np.testing.assert_allclose(second, rho * np.eye(3) / 3 + rho * np.outer(u, u), atol=1e-12)


def test_storage_fits_the_budget() -> None:
    assert StorageLayout("mixed16").bytes_per_cell <= 64
    assert StorageLayout("float32").bytes_per_cell == 80


def _taylor_green(n: int, u0: float) -> tuple[np.ndarray, np.ndarray, float]:
    k = 2 * np.pi / n
    x = np.arange(n)
    xx, yy, _ = np.meshgrid(x, x, x, indexing="ij")
    u = np.stack(
        [
            u0 * np.cos(k * xx) * np.sin(k * yy),
            -u0 * np.sin(k * xx) * np.cos(k * yy),
            np.zeros_like(xx, float),
        ],
        -1,
    )
    return np.ones((1, n, n, n)), u[None], k


@pytest.mark.parametrize("storage", ["mixed16", pytest.param("float32", marks=pytest.mark.slow)])
def test_taylor_green_energy_decays_at_2_nu_k2(kernels: str, storage: Storage) -> None:
    from shared.sim.backends import make_fluid

    n, nu = 16, 0.04  # a larger lattice viscosity than flight (τ = 0.62): a resolved decay
    fluid = make_fluid(n, 1, kernels=kernels, tau=0.5 + 3 * nu, storage=storage, periodic=True)
    rho, u, k = _taylor_green(n, 0.02)
    fluid.set_macroscopic(rho, u)
    energy = []
    for _ in range(120):
        fluid.step()
        r, v = fluid.macroscopic()
        energy.append(float((r * (v**2).sum(-1)).sum()))
    steps = np.arange(1, 121)
    window = slice(20, 120)  # past the start-up transient of an initial state without P
    rate = -np.polyfit(steps[window], np.log(energy)[window], 1)[0]
    expected = 2 * nu * (2 * k**2)  # E ∝ exp(−2ν|k|²t), |k|² = 2k²
    assert rate == pytest.approx(expected, rel=0.03)


def test_taylor_green_at_the_flight_settings_decays_at_the_molecular_rate(kernels: str) -> None:
    """The production collision (τ of the default air and lattice, the default subgrid
    constant) on a vortex of flight-like amplitude: u₀ = 0.02 lattice (1 m/s, the seed's
    speed scale), 16³, 1000 steps (the energy falls by about 7 %), fitted past the first
    100. A subgrid term that acts on smooth flow shows here (C = 0.14: 4.5× the rate)."""
    from shared.schemas import SimulationSpec
    from shared.sim.backends import make_fluid
    from shared.sim.units import LatticeUnits

    spec = SimulationSpec()
    tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
    nu = (tau - 0.5) / 3.0
    n, steps = 16, 1000
    fluid = make_fluid(n, 1, kernels=kernels, tau=tau, smagorinsky=spec.smagorinsky, periodic=True)
    rho, u, k = _taylor_green(n, 0.02)
    fluid.set_macroscopic(rho, u)
    energy = []
    for _ in range(steps):
        fluid.step()
        r, v = fluid.macroscopic()
        energy.append(float((r * (v**2).sum(-1)).sum()))
    t = np.arange(1, steps + 1)
    window = slice(100, steps)
    rate = -np.polyfit(t[window], np.log(energy)[window], 1)[0]
    assert rate == pytest.approx(2 * nu * (2 * k**2), rel=0.05)


def test_a_uniform_stream_at_the_flight_settings_stays_uniform(kernels: str) -> None:
    """A stream of 0.1 lattice (5 m/s, a diving seed's far field in the grid that travels
    with it: Mach 0.17) in a periodic 16³ box at the flight τ, with noise of 1e-4 on ρ and
    v: the noise must not grow. The regularised rebuild without the third-order
    non-equilibrium term amplified it about e-fold every 40 steps (3·10⁻² after 600
    steps, non-finite by 900), the start of the flights' divergences
    (docs/studies/divergence.md); with it the noise decays."""
    from shared.schemas import SimulationSpec
    from shared.sim.backends import make_fluid
    from shared.sim.units import LatticeUnits

    spec = SimulationSpec()
    tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
    n = 16
    stream = 0.1 * np.array([0.8, -0.48, 0.36])  # every off-diagonal stress component
    rng = np.random.default_rng(0)
    fluid = make_fluid(n, 1, kernels=kernels, tau=tau, periodic=True)
    fluid.set_macroscopic(
        1.0 + 1e-4 * rng.standard_normal((1, n, n, n)),
        stream + 1e-4 * rng.standard_normal((1, n, n, n, 3)),
    )
    for _ in range(1000):
        fluid.step()
    rho, v = fluid.macroscopic()
    assert np.isfinite(v).all()
    assert np.abs(v - stream).max() < 5e-4  # the initial noise's largest value is 4.6e-4
    assert np.abs(rho - 1.0).max() < 5e-4


def _distributions(fluid: object) -> np.ndarray:
    """(B, n, n, n, 27) f_i rebuilt from the stored moments, as the streaming rebuilds them:
    the third-order equilibrium at v* plus 4.5 w_i (H2(c_i):P + H3(c_i):a3), with the
    third-order coefficient a3 = sym(v* ⊗ P) of the recursive regularisation, written here
    with the full tensors (the kernels use its folded form)."""
    rho, v = fluid.macroscopic()  # type: ignore[attr-defined]
    p = fluid.second_order().astype(np.float64)  # type: ignore[attr-defined]
    v = v.astype(np.float64)
    rows = [[0, 3, 4], [3, 1, 5], [4, 5, 2]]
    stress = p[..., rows]  # (…, 3, 3) symmetric
    c = np.asarray(VELOCITIES, np.float64)
    eye = np.eye(3)
    h2 = np.einsum("ia,ib->iab", c, c) - eye / 3
    h3 = (
        np.einsum("ia,ib,ig->iabg", c, c, c)
        - (
            np.einsum("ia,bg->iabg", c, eye)
            + np.einsum("ib,ag->iabg", c, eye)
            + np.einsum("ig,ab->iabg", c, eye)
        )
        / 3
    )
    vp = np.einsum("...a,...bg->...abg", v, stress)
    a3 = vp + np.einsum("...abg->...bga", vp) + np.einsum("...abg->...gab", vp)
    f_neq = (
        4.5
        * np.asarray(WEIGHTS)
        * (np.einsum("iab,...ab->...i", h2, stress) + np.einsum("iabg,...abg->...i", h3, a3))
    )
    return equilibrium(rho.astype(np.float64), v) + f_neq


def _shear_layers(fluid: object, speed: float) -> None:
    n = fluid.n  # type: ignore[attr-defined]
    u = np.zeros((1, n, n, n, 3))
    u[:, :, : n // 2, :, 0] = speed  # two sharp layers in the periodic box: y = 0 and n/2
    u[:, :, n // 2 :, :, 0] = -speed
    fluid.set_macroscopic(np.ones((1, n, n, n)), u)  # type: ignore[attr-defined]


def test_the_positivity_limiter_keeps_every_distribution_non_negative(kernels: str) -> None:
    """Two velocity jumps of ±0.3 lattice (Mach 0.52) at the flight τ: without the limiter
    the collisions leave negative f_i in the jump (at ±0.2 the recursively regularised
    rebuild keeps every f_i positive by itself); with it none, and the stress it takes away
    damps the layers a little."""
    from shared.schemas import SimulationSpec
    from shared.sim.backends import make_fluid
    from shared.sim.units import LatticeUnits

    spec = SimulationSpec()
    tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
    lowest, fastest = {}, {}
    for limited in (False, True):
        fluid = make_fluid(16, 1, kernels=kernels, tau=tau, periodic=True, positivity=limited)
        _shear_layers(fluid, 0.3)
        mins = []
        for _ in range(20):
            fluid.step()
            mins.append(float(_distributions(fluid).min()))
        lowest[limited] = min(mins)
        fastest[limited] = float(fluid.health()[0, 2])
    assert lowest[False] < 0 < lowest[True]
    assert fastest[True] < fastest[False]


def test_the_positivity_limiter_leaves_smooth_flow_untouched(kernels: str) -> None:
    """The flight-settings Taylor–Green vortex with and without the limiter: the same bits
    at every step, because no rebuilt f_i comes near zero."""
    from shared.schemas import SimulationSpec
    from shared.sim.backends import make_fluid
    from shared.sim.units import LatticeUnits

    spec = SimulationSpec()
    tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
    rho, u, _ = _taylor_green(16, 0.02)
    plain, limited = (
        make_fluid(16, 1, kernels=kernels, tau=tau, periodic=True, positivity=on)
        for on in (False, True)
    )
    for fluid in (plain, limited):
        fluid.set_macroscopic(rho, u)
    for step in range(300):  # the two in lockstep, compared after each step
        plain.step()
        limited.step()
        for a, b in zip(
            (*plain.macroscopic(), plain.second_order()),
            (*limited.macroscopic(), limited.second_order()),
            strict=True,
        ):
            assert np.array_equal(a, b), f"the limiter changed the flow at step {step + 1}"


def test_empty_translating_domain_stays_uniform(kernels: str) -> None:
    """The frame accelerates (−ρa on the air) and the far field follows: no gradients."""
    from shared.sim.backends import make_fluid
    from shared.sim.fluid import PARAMS_WIDTH

    n = 16
    fluid = make_fluid(n, 1, kernels=kernels, tau=0.50018, smagorinsky=0.14)
    accel = np.array([2e-5, -1e-5, 3e-5])  # lattice units (≈ 10 m/s² at the defaults)
    params = np.zeros((1, PARAMS_WIDTH), np.float32)
    params[0, 9:12] = n / 2
    far = np.zeros(3)
    fluid.set_params(params)
    fluid.fill_uniform()
    for _ in range(200):
        params[0, 0:3] = accel
        params[0, 3:6] = far
        fluid.set_params(params)
        fluid.step()
        far = far - accel  # the far field is the air at −v_seed
    rho, v = fluid.macroscopic()
    spread = v[0].reshape(-1, 3).max(axis=0) - v[0].reshape(-1, 3).min(axis=0)
    # uniform: the face cells lag the interior by a few per cent of one step's acceleration,
    # and nothing grows from there
    assert np.all(spread < 0.05 * np.abs(accel).max())
    # and the air moves with the far field, to within one step of the frame's acceleration
    assert np.all(np.abs(v[0].reshape(-1, 3).mean(axis=0) - far) <= np.abs(accel) + 1e-9)
    assert abs(np.abs(far).max() - 200 * 3e-5) < 1e-9
    np.testing.assert_allclose(rho, 1.0, atol=1e-5)


def test_health_sees_non_finite_cells_and_the_density_band(kernels: str) -> None:
    from shared.sim.backends import make_fluid

    n = 8
    fluid = make_fluid(n, 2, kernels=kernels, tau=0.6)  # type: ignore[arg-type]
    rho, vel = fluid.macroscopic()
    rho[1, 2, 3, 4] = np.nan
    rho[0, 1, 1, 1] = 1.3
    vel[0, 5, 5, 5] = (0.1, 0.0, 0.0)
    fluid.set_macroscopic(rho, vel)
    health = fluid.health()
    assert health[1, 3] == 1 and health[0, 3] == 0  # the NaN is counted where it is
    assert health[0, 1] == pytest.approx(1.3) and health[0, 0] == pytest.approx(1.0)
    assert health[0, 2] == pytest.approx(0.01)
