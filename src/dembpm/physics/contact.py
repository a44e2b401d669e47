"""Contact models between spheres and with walls (theory.md, section 2).

Each sub-model is a small pure function of scalars returning a tuple of floats: they compile
with :data:`dembpm._jit.body` for the CPU kernels and with ``numba.cuda.jit(device=True)`` for a
GPU kernel unchanged (no NumPy, no allocation).  A model composes them for one contact: it
returns the force on body 1 (body 2 receives the opposite force) and what the torques on both
bodies are made of: n × F_t and the rolling friction's μ_r |F_n,el|, without the bodies' radii
and spins.  Each pair is computed once per step, by the kernel that owns the pair; each body's
torque follows from its sums of those over its contacts, its radius and its spin
(:func:`body_torque`), when the engine gathers its loads: the rolling torque's square root and
division once per body instead of twice per contact, 7 result slots per contact instead of 11.

Registry: a contact model is a :class:`ContactModel` — its normal sub-model and energy
(``@helper`` functions of its coefficients), how its coefficients follow from a pair's
properties, its time-step rule and the pair-property fields it reads — added by
:func:`register_contact_model` (the built-in ones at the end of this module; a model of one's
own from its own module, before the first simulation).  A pair-table row holds the pair's model
id (column ``P_MODEL``), the shared columns and the model's own coefficient slots (``P_COEF`` …);
:func:`normal_law` and :func:`energy_law` are generated from the registry, a branch per model,
and :func:`contact_force` and :func:`contact_energy` call them: the kernels and diagnostics call
only those two (and :func:`body_torque`, which is the same for every model).
See ARCHITECTURE.md "How to add a contact model".

==================  ====  ===========================================================  ==========
model               id    normal law / tangential stiffness                             theory.md
==================  ====  ===========================================================  ==========
``hertz-mindlin``   0     :func:`hertz_normal`, S_t = 8 G* a, damping factor 2√(5/6)   (14)–(19)
``hooke``           1     k_n ξ_n, S_t = k_t, damping factor 2                          (20)
==================  ====  ===========================================================  ==========

Shared by both: contact-point velocity (12), history rotation (17), the tangential spring with
its damping (18), the Coulomb limit (21), rolling friction (22) and the torques (23)
(:func:`tangential_loads`; the torques on each body from its radius and spin:
:func:`body_torque`).
"""
import inspect
import math
from dataclasses import dataclass
from pathlib import Path

from .._jit import body, helper
from ..layout import HERTZ_MINDLIN, HOOKE, N_MODEL_COEFFS, N_PAIR_COLUMNS, P_BETA, P_COEF, P_MODEL, P_MU_R, P_MU_S

#: positions in :func:`contact_force`'s result tuple (tests and callers that index it; the
#: kernels unpack it by name)
CF_F = slice(0, 3)                   # force on 1 [N]
CF_C = slice(3, 6)                   # n × F_t [N]
CF_H = slice(6, 9)                   # new stored tangential displacement [m]
CF_FEL = 9                           # |F_n,el| [N]
CF_MR = 10                           # μ_r |F_n,el| [N]
CF_LEN = 11

SQRT_5_6 = math.sqrt(5.0 / 6.0)
HERTZ_DAMPING = 2.0 * SQRT_5_6       # prefactor of the Hertz–Mindlin dashpots (15), (18)
HOOKE_DAMPING = 2.0                  # prefactor of the linear dashpots (20): exact restitution e

def damping_beta(restitution: float) -> float:
    """β = ln e / sqrt(ln² e + π²) (negative; 0 for e = 1) — theory.md (13)."""
    if restitution >= 1.0:
        return 0.0
    le = math.log(restitution)
    return le / math.sqrt(le * le + math.pi * math.pi)


def effective_moduli(E1, nu1, E2, nu2):
    """E* and G* of a pair, theory.md (10). Symmetric in 1 <-> 2 bit for bit."""
    a1 = (1.0 - nu1 * nu1) / E1
    a2 = (1.0 - nu2 * nu2) / E2
    g1 = 2.0 * (2.0 - nu1) * (1.0 + nu1) / E1
    g2 = 2.0 * (2.0 - nu2) * (1.0 + nu2) / E2
    return 1.0 / (a1 + a2), 1.0 / (g1 + g2)


@helper
def root(x):
    """√x of a non-negative x (every caller's argument is a product or ratio of positive
    quantities).  The ``abs`` changes no valid result; it lets LLVM prove the argument
    non-negative, so the square root compiles to the vectorisable instruction instead of a call
    to libm's errno-setting ``sqrt`` — which would keep the contact loop scalar."""
    return math.sqrt(abs(x))


@helper
def hertz_normal(overlap, Rstar, Estar):
    """Hertz, theory.md (14): elastic normal force magnitude (4/3) E* √R* ξ^{3/2}, S_n = 2 E* a and the
    contact radius a = √(R* ξ)."""
    a = root(Rstar * overlap)
    return (4.0 / 3.0) * Estar * a * overlap, 2.0 * Estar * a, a


@body
def hertz_energy(overlap, Rstar, Estar):
    """Elastic energy stored in a Hertz contact, (8/15) E* √R* ξ^{5/2} — theory.md (19)."""
    a = math.sqrt(Rstar * overlap)
    return (8.0 / 15.0) * Estar * a * overlap * overlap


@helper
def dashpot(factor, beta, stiffness, mstar):
    """Damping coefficient [kg/s] of a contact dashpot, −factor · β · √(S m*) (β ≤ 0): the force
    on body 1 is this times the relative velocity — theory.md (15), (18), (20)."""
    return -factor * beta * root(stiffness * mstar)


@helper
def linear_energy(overlap, kn):
    """Elastic energy stored in a linear (Hooke) contact, ½ k_n ξ² — theory.md (20)."""
    return 0.5 * kn * overlap * overlap


@helper
def rotate_history(hx, hy, hz, nx, ny, nz):
    """Project the stored tangential displacement onto the tangent plane of n and rescale it to
    its previous length (MUSEN), theory.md (17)."""
    old2 = hx * hx + hy * hy + hz * hz
    if old2 == 0.0:
        return 0.0, 0.0, 0.0
    d = hx * nx + hy * ny + hz * nz
    px = hx - d * nx
    py = hy - d * ny
    pz = hz - d * nz
    new2 = px * px + py * py + pz * pz
    if new2 == 0.0:
        return 0.0, 0.0, 0.0
    s = root(old2 / new2)
    return px * s, py * s, pz * s


@helper
def coulomb_limit(fx, fy, fz, fmax):
    """Coulomb cap, theory.md (21): returns (scale, capped) with scale applied to the spring force."""
    f2 = fx * fx + fy * fy + fz * fz
    if f2 > fmax * fmax:
        return fmax / math.sqrt(f2), 1.0
    return 1.0, 0.0


@helper
def rolling_torque(M, wx, wy, wz):
    """Rolling friction, theory.md (22): −M ω/|ω| on a body with its own spin ω, M the size
    (μ_r R |F_n,el|, or the sum of it over the body's contacts: they all point along −ω̂)."""
    w2 = wx * wx + wy * wy + wz * wz
    if w2 == 0.0:
        return 0.0, 0.0, 0.0
    s = -M / math.sqrt(w2)
    return s * wx, s * wy, s * wz


@helper
def body_torque(R, cx, cy, cz, mr, wx, wy, wz):
    """The contact torque on a body of radius R and spin ω, theory.md (22), (23): from C = n × F_t
    and m_r = μ_r |F_n,el| of one contact — or their sums over all the body's contacts, as the
    engine gathers them — the torque R C − R m_r ω̂ and the size R m_r of its rolling part (for
    the spin limit (22a)).  Returns (T_x, T_y, T_z, M_r)."""
    M = R * mr
    rx, ry, rz = rolling_torque(M, wx, wy, wz)
    return R * cx + rx, R * cy + ry, R * cz + rz, M


@helper
def contact_velocity(nx, ny, nz, R1, R2, v1x, v1y, v1z, w1x, w1y, w1z, v2x, v2y, v2z, w2x, w2y, w2z):
    """Relative velocity of the contact point, rotation included — theory.md (12).
    Returns (v_n, v_t,x, v_t,y, v_t,z)."""
    r1x = R1 * nx
    r1y = R1 * ny
    r1z = R1 * nz
    r2x = -R2 * nx
    r2y = -R2 * ny
    r2z = -R2 * nz
    c1x = w1y * r1z - w1z * r1y
    c1y = w1z * r1x - w1x * r1z
    c1z = w1x * r1y - w1y * r1x
    c2x = w2y * r2z - w2z * r2y
    c2y = w2z * r2x - w2x * r2z
    c2z = w2x * r2y - w2y * r2x
    vrx = (v2x + c2x) - (v1x + c1x)
    vry = (v2y + c2y) - (v1y + c1y)
    vrz = (v2z + c2z) - (v1z + c1z)
    vn = nx * vrx + ny * vry + nz * vrz
    return vn, vrx - vn * nx, vry - vn * ny, vrz - vn * nz


@helper
def tangential_force(sx, sy, sz, ux, uy, uz, St, damp, beta, mstar, vtx, vty, vtz, fmax):
    """Tangential force from the spring force s = S_t ξ_t: spring plus damping (18), or the
    Coulomb limit (21) with the history reset to F_t / S_t.  Returns (F_t, new ξ_t).
    (Each branch returns: Numba's inliner rejects variables assigned in several branches.)"""
    scale, capped = coulomb_limit(sx, sy, sz, fmax)
    if capped > 0.0:
        Ftx = sx * scale
        Fty = sy * scale
        Ftz = sz * scale
        if St > 0.0:
            return Ftx, Fty, Ftz, Ftx / St, Fty / St, Ftz / St
        return Ftx, Fty, Ftz, ux, uy, uz
    ct = dashpot(damp, beta, St, mstar)
    return sx + ct * vtx, sy + ct * vty, sz + ct * vtz, ux, uy, uz


@helper
def tangential_loads(nx, ny, nz, fn, fel, St, damp, beta, mstar, mu_s, mu_r, vtx, vty, vtz, hx, hy, hz, dt):
    """The part both contact models share, given the normal force ``fn`` on 1 along n, the elastic
    normal force magnitude ``fel`` and the tangential stiffness ``St``: history rotation and
    increment (17), spring with damping (18) or the Coulomb limit (21), the lever-free torque
    C = n × F_t of (23) and the rolling friction's m_r = μ_r |F_n,el| of (22).  Returns the tuple
    of :func:`contact_force`."""
    Fnx = fn * nx
    Fny = fn * ny
    Fnz = fn * nz
    rx_, ry_, rz_ = rotate_history(hx, hy, hz, nx, ny, nz)
    ux = rx_ + vtx * dt
    uy = ry_ + vty * dt
    uz = rz_ + vtz * dt
    sx = St * ux
    sy = St * uy
    sz = St * uz
    Ftx, Fty, Ftz, gx, gy, gz = tangential_force(sx, sy, sz, ux, uy, uz, St, damp, beta, mstar,
                                                 vtx, vty, vtz, mu_s * abs(fn))
    return (Fnx + Ftx, Fny + Fty, Fnz + Ftz,
            ny * Ftz - nz * Fty, nz * Ftx - nx * Ftz, nx * Fty - ny * Ftx,
            gx, gy, gz, fel, mu_r * fel)


@body
def limited_spin(wx, wy, wz, dx, dy, dz, droll):
    """The spin after one kick, theory.md (22a): ``w`` the spin before, ``d`` = (h/I) T the kick
    of the whole torque (rolling part −M_r ω̂ included, ω̂ = w/|w|), ``droll`` = (h/I) M_r its
    rolling part's size.  The rolling torque resists but never reverses the spin: if the full kick
    would carry the spin component along ω̂ below zero, the rolling torque is cut to what brings
    it to zero (and to nothing if the other torques reverse it by themselves).  Unlimited, the
    result is w + d to the bit."""
    nx = wx + dx
    ny = wy + dy
    nz = wz + dz
    w2 = wx * wx + wy * wy + wz * wz
    if droll <= 0.0 or w2 == 0.0:
        return nx, ny, nz
    inv = 1.0 / math.sqrt(w2)
    ux = wx * inv
    uy = wy * inv
    uz = wz * inv
    ax = nx + droll * ux               # the spin without the rolling torque
    ay = ny + droll * uy
    az = nz + droll * uz
    s = ax * ux + ay * uy + az * uz
    if s >= droll:
        return nx, ny, nz
    if s > 0.0:
        return ax - s * ux, ay - s * uy, az - s * uz
    return ax, ay, az


# ---------------------------------------------------------------- the models and their registry
@helper
def hertz_mindlin_normal(k0, k1, k2, k3, beta, overlap, Rstar, mstar, vn):
    """Hertz–Mindlin's normal sub-model, theory.md (14)–(16), with its coefficients k0 = E*,
    k1 = G* [Pa]: returns (F_n on 1 along n, |F_n,el|, S_t = 8 G* a, dashpot prefactor)."""
    fel, Sn, a = hertz_normal(overlap, Rstar, k0)
    return -fel + dashpot(HERTZ_DAMPING, beta, Sn, mstar) * vn, fel, 8.0 * k1 * a, HERTZ_DAMPING


@helper
def hertz_mindlin_energy(k0, k1, k2, k3, overlap, Rstar):
    """Hertz–Mindlin's stored elastic energy [J], theory.md (19) (k0 = E*)."""
    return hertz_energy(overlap, Rstar, k0)


@helper
def hooke_normal(k0, k1, k2, k3, beta, overlap, Rstar, mstar, vn):
    """Hooke's normal sub-model, theory.md (20), with its coefficients k0 = k_n, k1 = k_t [N/m]."""
    fel = k0 * overlap
    return -fel + dashpot(HOOKE_DAMPING, beta, k0, mstar) * vn, fel, k1, HOOKE_DAMPING


@helper
def hooke_energy(k0, k1, k2, k3, overlap, Rstar):
    """Hooke's stored elastic energy [J], theory.md (20) (k0 = k_n)."""
    return linear_energy(overlap, k0)


def spring_time(m_star, stiffness) -> float:
    """theory.md (7): 2 √(m*/k) [s], the leapfrog stability limit of a linear contact spring of
    stiffness k [N/m] between bodies of reduced mass m* [kg] (the form of the bond time (6))."""
    return 2.0 * math.sqrt(m_star / stiffness)


@dataclass(frozen=True)
class ContactModel:
    """One contact model of the registry: everything about it that the engine, the parameter
    objects and the time-step advisor use, so that a model is one module (see ARCHITECTURE.md,
    "How to add a contact model").

    * ``normal(k0, k1, k2, k3, β, ξ, R*, m*, v_n)``: its normal sub-model, a ``@helper`` (compiled
      for the CPU kernels and as a CUDA device function alike) returning (F_n on body 1 along n,
      |F_n,el|, tangential stiffness S_t, dashpot prefactor); the tangential, Coulomb and rolling
      sub-models are shared (:func:`tangential_loads`);
    * ``energy(k0, k1, k2, k3, ξ, R*)``: its stored elastic energy [J], a ``@helper``;
    * ``coefficients(pair, E*, G*)``: its N_MODEL_COEFFS-at-most coefficient slots of the pair
      table (k0, k1, … in ``coefficient_names``' order) from a pair's properties and the pair's
      effective moduli [Pa];
    * ``critical_time(coefficients, m*, t_R)``: its time-step rule [s] for a contact of reduced
      mass m* [kg] (the lightest bodies of the pair) whose particles' Rayleigh time is t_R [s];
    * ``parameters``: the pair-property fields it reads (``required``: those that must be set);
      any other model-parameter field set on a pair of this model is refused.
    """
    name: str
    id: int
    normal: object
    energy: object
    coefficients: object
    critical_time: object
    coefficient_names: tuple = ()
    parameters: tuple = ()
    required: tuple = ()
    theory: str = ""


#: the contact models by name (:func:`register_contact_model`)
CONTACT_MODELS: dict = {}
#: the model every pair-table row of an unregistered id would fall to (the dispatch's last branch)
DEFAULT_CONTACT_MODEL = "hertz-mindlin"


def contact_model(key) -> ContactModel:
    """A registered model by name or id (KeyError if there is none)."""
    for m in CONTACT_MODELS.values():
        if key == m.name or (not isinstance(key, str) and key == m.id):
            return m
    raise KeyError(key)


def _dispatch_source(kind: str) -> str:
    """Source of ``normal_law`` or ``energy_law``: a branch per registered model on
    ``row[P_MODEL]``, each returning (Numba's inliner needs every branch to return), the
    default model last."""
    ks = ", ".join(f"row[P_COEF + {i}]" for i in range(N_MODEL_COEFFS))
    if kind == "normal":
        head, call = "normal_law(row, overlap, Rstar, mstar, vn)", f"({ks}, row[P_BETA], overlap, Rstar, mstar, vn)"
    else:
        head, call = "energy_law(row, overlap, Rstar)", f"({ks}, overlap, Rstar)"
    lines = [f"def {head}:"]
    for m in sorted(CONTACT_MODELS.values(), key=lambda m: m.id):
        if m.name != DEFAULT_CONTACT_MODEL:
            lines.append(f"    if row[P_MODEL] == {m.id}:")
            lines.append(f"        return _{kind}_{m.id}{call}")
    lines.append(f"    return _{kind}_{contact_model(DEFAULT_CONTACT_MODEL).id}{call}")
    return "\n".join(lines) + "\n"


def _build_dispatch() -> None:
    """(Re)generate :func:`normal_law` and :func:`energy_law` from the registry: plain
    ``@helper`` functions that :func:`contact_force` and :func:`contact_energy` call, so both
    targets compile them like any other sub-model."""
    for kind in ("normal", "energy"):
        env = {"P_MODEL": P_MODEL, "P_BETA": P_BETA, "P_COEF": P_COEF}
        env.update({f"_{kind}_{m.id}": getattr(m, kind) for m in CONTACT_MODELS.values()})
        exec(compile(_dispatch_source(kind), f"<dembpm: {kind} law of the registered contact models>", "exec"), env)
        fn = env[f"{kind}_law"]
        fn.__module__ = __name__
        fn.__doc__ = (f"The {kind} sub-model of the pair's model: a branch per registered model on row[P_MODEL] "
                      f"(generated by _build_dispatch; models: {', '.join(sorted(CONTACT_MODELS))}).")
        globals()[f"{kind}_law"] = helper(fn)


def register_contact_model(model: ContactModel) -> ContactModel:
    """Add a contact model: pairs select it by ``model=<name>`` in their properties, and the CPU
    kernels, the CUDA kernels, the energies and the time-step advisor use it with no other
    change.  Only before the first compiled call of the process (the kernels inline the model
    laws): a registered module's source then also keys the kernel cache."""
    from .. import _jit
    what = f"contact model {getattr(model, 'name', model)!r}"
    if not isinstance(model, ContactModel):
        raise ValueError(f"{what}: register a ContactModel, got {type(model).__name__}")
    if not isinstance(model.name, str) or not model.name or model.name in CONTACT_MODELS:
        raise ValueError(f"{what}: the name must be a new non-empty string; registered: {sorted(CONTACT_MODELS)}")
    if not isinstance(model.id, int) or isinstance(model.id, bool) or model.id < 0 or \
            model.id in {m.id for m in CONTACT_MODELS.values()}:
        raise ValueError(f"{what}: the id must be a new integer >= 0; taken: "
                         f"{sorted(m.id for m in CONTACT_MODELS.values())}")
    for fld in ("normal", "energy"):
        if not getattr(getattr(model, fld), "dembpm_helper", False):
            raise ValueError(f"{what}: {fld} must be a dembpm._jit.helper function (it compiles for CPU and CUDA)")
    if len(model.coefficient_names) > N_MODEL_COEFFS:
        raise ValueError(f"{what}: at most {N_MODEL_COEFFS} coefficients (pair-table slots), got "
                         f"{len(model.coefficient_names)}")
    done = _jit.compiled()
    if done:
        raise ValueError(f"{what}: register contact models before the first compiled call of the process "
                         f"(already compiled: {', '.join(done[:3])}{' …' if len(done) > 3 else ''})")
    CONTACT_MODELS[model.name] = model
    _build_dispatch()
    src = inspect.getsourcefile(model.normal)
    if src and not Path(src).resolve().is_relative_to(Path(__file__).resolve().parents[1]):
        _jit.add_sources({src, inspect.getsourcefile(model.energy) or src})
    return model


def _hertz_coefficients(pair, Estar, Gstar) -> tuple:
    return (Estar, Gstar)


def _hooke_coefficients(pair, Estar, Gstar) -> tuple:
    kn = pair.normal_stiffness
    kt = pair.tangential_stiffness
    return (kn, HOOKE_TANGENTIAL_RATIO * kn if kt is None else kt)


def _hertz_time(coefficients, m_star, rayleigh) -> float:
    return rayleigh


def _hooke_time(coefficients, m_star, rayleigh) -> float:
    return spring_time(m_star, coefficients[0])


HOOKE_TANGENTIAL_RATIO = 2.0 / 7.0     # default k_t / k_n of the linear model (LAMMPS's default)

normal_law = energy_law = None          # the registry's dispatch: generated by _build_dispatch


@body
def contact_force(nx, ny, nz, overlap, R1, R2, Rstar, mstar,
                  v1x, v1y, v1z, w1x, w1y, w1z,
                  v2x, v2y, v2z, w2x, w2y, w2z,
                  hx, hy, hz, row, dt):
    """One contact 1 -> 2 (n from 1 to 2, overlap > 0) with the model of its pair-table ``row``
    (the N_PAIR_COLUMNS values in column order, :mod:`dembpm.layout`): the one entry point the
    kernels call.  theory.md (12), (14)–(18) or (20), (21)–(23).

    Returns (Fx, Fy, Fz, Cx, Cy, Cz, hx, hy, hz, Fn_el, m_r): the force on 1 (2 receives −F), the
    lever-free torque C = n × F_t (each body's torque is R_i C plus its own rolling torque,
    theory.md (23), (22): :func:`body_torque` gives it from C and m_r — for one contact, or for a
    body's sums of them, as the engine gathers its contacts), the updated stored tangential
    displacement, the elastic normal force magnitude and m_r = μ_r |F_n,el|.  A wall is body 2 with
    R2 = 0, zero spin, Rstar = R1 and mstar = m1."""
    vn, vtx, vty, vtz = contact_velocity(nx, ny, nz, R1, R2, v1x, v1y, v1z, w1x, w1y, w1z,
                                         v2x, v2y, v2z, w2x, w2y, w2z)
    fn, fel, St, damp = normal_law(row, overlap, Rstar, mstar, vn)
    return tangential_loads(nx, ny, nz, fn, fel, St, damp, row[P_BETA], mstar, row[P_MU_S], row[P_MU_R],
                            vtx, vty, vtz, hx, hy, hz, dt)




@body
def contact_energy(overlap, Rstar, row):
    """Elastic energy [J] stored in a contact with the model of its pair-table ``row``."""
    return energy_law(row, overlap, Rstar)


def model_row(model, beta, mu_s, mu_r, coefficients) -> tuple:
    """A pair-table row (column order, :mod:`dembpm.layout`) of a pair of ``model`` (name or id)
    with these coefficients (unused slots 0)."""
    m = contact_model(model)
    ks = tuple(float(k) for k in coefficients)
    if len(ks) > N_MODEL_COEFFS:
        raise ValueError(f"model_row: at most {N_MODEL_COEFFS} coefficients, got {len(ks)}")
    row = [0.0] * N_PAIR_COLUMNS
    row[P_MODEL], row[P_BETA], row[P_MU_S], row[P_MU_R] = float(m.id), float(beta), float(mu_s), float(mu_r)
    row[P_COEF:P_COEF + len(ks)] = ks
    return tuple(row)


def hertz_row(Estar, Gstar, beta, mu_s, mu_r) -> tuple:
    """A pair-table row (column order) of a Hertz–Mindlin pair."""
    return model_row(HERTZ_MINDLIN, beta, mu_s, mu_r, (Estar, Gstar))


def hooke_row(kn, kt, beta, mu_s, mu_r) -> tuple:
    """A pair-table row (column order) of a linear (Hooke) pair."""
    return model_row(HOOKE, beta, mu_s, mu_r, (kn, kt))


def hertz_mindlin(nx, ny, nz, overlap, R1, R2, Rstar, mstar, v1x, v1y, v1z, w1x, w1y, w1z,
                  v2x, v2y, v2z, w2x, w2y, w2z, hx, hy, hz, pair, dt):
    """:func:`contact_force` of a Hertz–Mindlin pair with ``pair`` = (E*, G*, β, μ_s, μ_r) (tests, GPU checks)."""
    return contact_force(nx, ny, nz, overlap, R1, R2, Rstar, mstar, v1x, v1y, v1z, w1x, w1y, w1z,
                         v2x, v2y, v2z, w2x, w2y, w2z, hx, hy, hz, hertz_row(*pair), dt)


def hooke(nx, ny, nz, overlap, R1, R2, Rstar, mstar, v1x, v1y, v1z, w1x, w1y, w1z,
          v2x, v2y, v2z, w2x, w2y, w2z, hx, hy, hz, pair, dt):
    """:func:`contact_force` of a linear pair with ``pair`` = (k_n, k_t, β, μ_s, μ_r) (tests)."""
    return contact_force(nx, ny, nz, overlap, R1, R2, Rstar, mstar, v1x, v1y, v1z, w1x, w1y, w1z,
                         v2x, v2y, v2z, w2x, w2y, w2z, hx, hy, hz, hooke_row(*pair), dt)


register_contact_model(ContactModel(
    "hertz-mindlin", HERTZ_MINDLIN, hertz_mindlin_normal, hertz_mindlin_energy, _hertz_coefficients, _hertz_time,
    coefficient_names=("E* [Pa]", "G* [Pa]"), theory="(14)-(19)"))
register_contact_model(ContactModel(
    "hooke", HOOKE, hooke_normal, hooke_energy, _hooke_coefficients, _hooke_time,
    coefficient_names=("k_n [N/m]", "k_t [N/m]"), parameters=("normal_stiffness", "tangential_stiffness"),
    required=("normal_stiffness",), theory="(20)"))
