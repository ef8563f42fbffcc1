"""spinrig.sim: where a spinning tennis ball launched from the rig lands at its second bounce.

    from spinrig import sim
    sim.predict(-10).distance_m                 # default: slide law, Stepanek aero, `rig` profile
    sim.predict_many(np.linspace(-16, 16, 33), model="roll", profile="physics", mu=0.5)
    sim.uncertainty(10, method="mc", n=1000)
    sim.aim(3.3)                                # spins that land there

The physics is in sim/MODEL.md; parameters by name in sim/params.py. The names below load their
module on first use (PEP 562), so `import spinrig.sim` is instant and a single prediction needs
neither numpy (loaded by the array functions), scipy (the fit) nor matplotlib (the plots).
"""

import importlib

_EXPORTS = {
    "predict": "model",
    "predict_many": "model",
    "Prediction": "model",
    "BounceVelocity": "model",
    "Trajectory": "model",
    "uncertainty": "uncertainty",
    "Uncertainty": "uncertainty",
    "aim": "aim",
    "OutOfReach": "aim",
    "fit_parameters": "fitting",
    "FitError": "fitting",
    "FitResult": "fitting",
    "Profile": "profiles",
    "ProfileError": "profiles",
    "list_profiles": "profiles",
    "load_profile": "profiles",
    "save_user_profile": "profiles",
    "user_profile_dir": "profiles",
    "PARAMETERS": "params",
    "SimOptions": "options",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        home = _EXPORTS[name]
        module = importlib.import_module(f"spinrig.sim.{home}")
        # bind all of that module's exports at once: importing spinrig.sim.aim sets sim.aim to the
        # module, which would otherwise hide the function aim() after a first sim.OutOfReach
        globals().update({export: getattr(module, export) for export, where in _EXPORTS.items() if where == home})
        return globals()[name]
    try:
        value = importlib.import_module(f"spinrig.sim.{name}")  # a submodule, e.g. sim.essay
    except ModuleNotFoundError as exc:
        if exc.name != f"spinrig.sim.{name}":
            raise
        raise AttributeError(f"module 'spinrig.sim' has no attribute {name!r}") from None
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
