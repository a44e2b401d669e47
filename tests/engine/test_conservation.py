"""Free bonded cluster (27 spheres, 50+ elastic bonds, contacts on), no damping (e = 1), no
walls, no gravity, 10⁴ steps.

* Linear momentum: Newton's third law holds bit for bit in every contact and bond, so the total
  changes only by the rounding of per-particle sums: bound 1e-12 of the momentum scale.
* Angular momentum without friction: every torque pair cancels up to rounding (bond torques
  T_L + T_R = −b × F_t): bound 1e-10 relative (measured ~2e-13).  With sliding friction the
  tangential force acts with the lever R_i n rather than at the contact point, the standard
  DEM approximation, which breaks the balance by ~overlap/R: checked on an oblique impact.
* Energy (kinetic + bond elastic + Hertz elastic): leapfrog kinetic energy uses half-step
  velocities, which makes the total fluctuate at O(dt) — 0.75 % at the advised dt, 0.2 % at
  dt/4, measured.  Bounds: 1.5 % at the advised dt and 0.5 % at dt/4 (first order, no secular
  drift).
"""
import numpy as np

from factories import bonded_cluster, materials

FRICTIONLESS = dict(restitution=1.0, sliding=0.0, rolling=0.0)


def run_cluster(dt_factor=1.0, **mat):
    sim = bonded_cluster(n_side=3, mats=materials(**mat))
    if dt_factor != 1.0:
        sim = bonded_cluster(n_side=3, mats=materials(**mat), dt=sim.dt * dt_factor)
    sim.run(int(10000 / dt_factor), output_interval=int(500 / dt_factor))
    return sim


def deviations(sim):
    outs = sim.outputs
    p = np.array([o.momentum for o in outs])
    p_scale = np.sum(sim.mass * np.linalg.norm(sim.velocity, axis=1))
    L = np.array([o.angular_momentum for o in outs])
    E = np.array([o.kinetic_energy + o.bond_energy + o.contact_energy for o in outs])
    return (np.max(np.abs(p - p[0])) / p_scale, np.max(np.linalg.norm(L - L[0], axis=1)) / np.linalg.norm(L[0]),
            np.max(np.abs(E - E[0])) / E[0])


def test_frictionless_cluster_conserves_momentum_angular_momentum_energy():
    sim = run_cluster(**FRICTIONLESS)
    dp, dL, dE = deviations(sim)
    assert dp < 1e-12
    assert dL < 1e-10
    assert dE < 1.5e-2
    assert sim.outputs[-1].active_bonds == len(sim._bL)      # nothing broke
    assert min(o.contacts for o in sim.outputs) > 0          # contacts really acted


def test_energy_error_is_first_order_in_dt():
    _, _, dE = deviations(run_cluster(0.25, **FRICTIONLESS))
    assert dE < 5e-3


def test_oblique_frictional_impact_angular_momentum():
    """Two spheres collide off-centre with sliding friction: the only angular-momentum error is
    the lever-arm approximation, of the order of the relative overlap ξ/R."""
    from dembpm.engine import Particles, Simulation
    R = 1e-3
    p = Particles([[0, 0, 0], [2.001 * R, 1.0 * R, 0]], [R, R], [0, 0], velocity=[[0.1, 0, 0], [-0.1, 0, 0]])
    sim = Simulation(p, materials(1.0, 0.5, 0.0), gravity=(0, 0, 0))
    sim.run(6000, output_interval=20)
    L = np.array([o.angular_momentum for o in sim.outputs])
    ov = max(o.overlap_max for o in sim.outputs) / R
    assert ov > 1e-3 and np.linalg.norm(sim.angular_velocity) > 1.0     # a real frictional contact
    assert np.linalg.norm(L[-1] - L[0]) / np.linalg.norm(L[0]) < 2 * ov
    dp = np.abs(np.array([o.momentum for o in sim.outputs]) - sim.outputs[0].momentum).max()
    assert dp < 1e-12 * 2 * sim.mass[0] * 0.1
