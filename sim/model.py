"""predict(): launch, flight, bounce, flight: the distance to the second bounce, one spin or many.

A single prediction runs on floats and never imports numpy (start-up time of `rig predict`).
"""

import math
from dataclasses import asdict, dataclass

from spinrig.sim import params as P
from spinrig.sim.aero import DEFAULT_AERO, coefficients, drag_constant
from spinrig.sim.bounce import LAWS
from spinrig.sim.flight import fly, sample
from spinrig.sim.profiles import DEFAULT_PROFILE, MODELS, load_profile

SCALAR_BATCH = 16  # up to this many lanes, a loop over floats beats numpy's per-call overhead


@dataclass(frozen=True)
class BounceVelocity:
    """Velocity of the centre just before (in) and after (out) the first bounce, m/s."""

    vx_in: float
    vy_in: float
    vx_out: float
    vy_out: float


@dataclass(frozen=True)
class Trajectory:
    """The centre's path (m) from launch to the second contact; `bounce_index` is the first contact."""

    x: list
    y: list
    bounce_index: int


@dataclass(frozen=True)
class Prediction:
    """One prediction (floats) or many (numpy arrays of one shape), positive spin = topspin."""

    spin_hz: float
    model: str
    aero: str
    profile: str
    params: dict
    distance_m: float
    first_bounce_m: float
    flight_times_s: tuple
    bounce_velocity: BounceVelocity
    spin_after_bounce_hz: float
    trajectory: Trajectory | None = None

    def to_dict(self):
        """JSON-ready: arrays become lists; the trajectory is left out (see `.trajectory`)."""
        doc = asdict(self)
        doc.pop("trajectory")
        return _plain(doc)


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value.tolist() if hasattr(value, "tolist") else value


def model_name(model, profile):
    """The bounce law to use: `model`, else the profile's default, else `slide`."""
    name = model or profile.model or "slide"
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; valid: {', '.join(MODELS)}")
    return name


def _simulate(spin, p, law, co, record=False):
    """(first contact x, second contact x, t1, t2, bounce velocities, R omega after, nodes).

    Floats or arrays. Launch: v_x0 = speed cos(angle),
    v_y0 = speed sin(angle) - (launch_vy_per_hz + launch_vy_per_hz2 |spin|) spin.
    """
    radius, g = p["radius"], p["g"]
    c = drag_constant(p["rho"], radius, p["mass"])
    r_omega = radius * 2.0 * math.pi * spin
    angle = p["angle_deg"] * (math.pi / 180.0)
    if isinstance(angle, float):
        cos, sin = math.cos(angle), math.sin(angle)
    else:
        import numpy as np

        cos, sin = np.cos(angle), np.sin(angle)
    vx0 = p["speed"] * cos
    vy0 = p["speed"] * sin - (p["launch_vy_per_hz"] + p["launch_vy_per_hz2"] * abs(spin)) * spin
    nodes1, nodes2 = ([], []) if record else (None, None)
    x1, vx1, vy1, t1 = fly(0.0, p["height"], vx0, vy0, r_omega, c, g, co, radius, nodes=nodes1)
    vx2, vy2, r_omega2 = LAWS[law](
        vx1, vy1, r_omega, mu=p["mu"], e_y=p["e_y"], k=p["k"], g=g, contact_time=p["contact_time"], e_x=p["e_x"]
    )
    x2, _, _, t2 = fly(x1, radius, vx2, vy2, r_omega2, c, g, co, radius, nodes=nodes2)
    return x1, x2, t1, t2, (vx1, vy1, vx2, vy2), r_omega2, (nodes1, nodes2)


def _prediction(spin, law, aero, profile, p, sim, trajectory=None):
    x1, x2, t1, t2, velocities, r_omega2, _ = sim
    return Prediction(
        spin_hz=spin,
        model=law,
        aero=aero,
        profile=profile,
        params=p,
        distance_m=x2,
        first_bounce_m=x1,
        flight_times_s=(t1, t2),
        bounce_velocity=BounceVelocity(*velocities),
        spin_after_bounce_hz=r_omega2 / (2.0 * math.pi * p["radius"]),
        trajectory=trajectory,
    )


def predict(spin_hz, *, model=None, aero=DEFAULT_AERO, profile=DEFAULT_PROFILE, trajectory=False, **params):
    """Where the ball lands at its second bounce, launched with `spin_hz` (negative = backspin).

    model: slide | roll | grip (bounce laws, sim/bounce.py) or essay (the essay's program,
    sim/essay.py); None takes the profile's default, else slide. aero: stepanek | cross.
    profile: a name (`rig` fitted to the essay's measurements, `physics` the essay's constants,
    or a user profile) or a Profile. params: any of sim/params.py by name, on top of the profile.
    trajectory=True also returns the path of the centre (for pictures).
    Raises ValueError on unknown names, values out of range, or a ball that never comes down.
    """
    prof = load_profile(profile)
    law = model_name(model, prof)
    spin = float(spin_hz)
    if not math.isfinite(spin):
        raise ValueError(f"spin must be a finite number of Hz, got {spin_hz!r}")
    if law == "essay":
        from spinrig.sim import essay

        return essay.predict(spin, trajectory=trajectory, **params)
    p = P.resolve(prof.params, params)
    co = coefficients(aero)
    sim = _simulate(spin, p, law, co, record=trajectory)
    if math.isnan(sim[1]):
        raise ValueError(f"at {spin:g} Hz with these parameters the ball does not come down to the ground")
    path = None
    if trajectory:
        nodes1, nodes2 = sim[6]
        (xa, ya), (xb, yb) = sample(nodes1), sample(nodes2)
        path = Trajectory(x=xa + xb[1:], y=ya + yb[1:], bounce_index=len(xa) - 1)
    return _prediction(spin, law, aero, prof.name, p, sim, path)


def predict_many(spins_hz, *, model=None, aero=DEFAULT_AERO, profile=DEFAULT_PROFILE, **params):
    """predict() over numpy arrays: `spins_hz` and any parameter may be arrays (broadcast together).

    Returns one Prediction whose numbers are arrays of the broadcast shape; a lane whose ball
    never comes down is NaN. Large batches run as numpy lanes, small ones as a loop over floats.
    """
    import numpy as np

    prof = load_profile(profile)
    law = model_name(model, prof)
    spins = np.asarray(spins_hz, dtype=float)
    if not np.all(np.isfinite(spins)):
        raise ValueError("spins must be finite numbers of Hz")
    if law == "essay":
        p = P.resolve({}, params)
    else:
        p = P.resolve(prof.params, params)
        co = coefficients(aero)
    shape = np.broadcast_shapes(spins.shape, *(np.shape(v) for v in p.values()))
    if law == "essay" or math.prod(shape) <= SCALAR_BATCH:
        return _stacked(spins, p, shape, law, aero, prof, params)
    lanes = {k: np.broadcast_to(v, shape) if np.ndim(v) else v for k, v in p.items()}
    spin_lanes = np.broadcast_to(spins, shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        sim = _simulate(spin_lanes, lanes, law, co)
    return _prediction(spin_lanes, law, aero, prof.name, lanes, sim)


def _stacked(spins, p, shape, law, aero, prof, overrides):
    """A loop of scalar predictions, stacked into arrays of `shape` (essay mode, small batches)."""
    import numpy as np

    spins = np.broadcast_to(spins, shape)
    lanes = {k: np.broadcast_to(v, shape) for k, v in p.items()}
    rows = []
    for i in np.ndindex(shape):
        values = {k: float(v[i]) for k, v in lanes.items()}
        if law == "essay":
            given = {k: values[k] for k in overrides}
            rows.append(predict(float(spins[i]), model=law, **given))
            continue
        sim = _simulate(float(spins[i]), values, law, coefficients(aero))
        rows.append(_prediction(float(spins[i]), law, aero, prof.name, values, sim))
    first = rows[0] if rows else None

    def stack(get):
        return np.array([get(r) for r in rows], dtype=float).reshape(shape)

    return Prediction(
        spin_hz=np.array(spins, dtype=float),
        model=law,
        aero=first.aero if first else aero,
        profile=first.profile if first else prof.name,
        params=lanes,
        distance_m=stack(lambda r: r.distance_m),
        first_bounce_m=stack(lambda r: r.first_bounce_m),
        flight_times_s=(stack(lambda r: r.flight_times_s[0]), stack(lambda r: r.flight_times_s[1])),
        bounce_velocity=BounceVelocity(
            *(stack(lambda r, f=f: getattr(r.bounce_velocity, f)) for f in ("vx_in", "vy_in", "vx_out", "vy_out"))
        ),
        spin_after_bounce_hz=stack(lambda r: r.spin_after_bounce_hz),
    )
