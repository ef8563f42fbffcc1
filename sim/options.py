"""A choice of model, aero, profile and parameter overrides, as the simulation's callers pass it around."""

from dataclasses import dataclass, field

from spinrig.sim.aero import DEFAULT_AERO
from spinrig.sim.params import sense
from spinrig.sim.profiles import DEFAULT_PROFILE, load_profile


@dataclass(frozen=True)
class SimOptions:
    """What the user chose with --model/--aero/--profile/--set."""

    model: str | None = None
    aero: str = DEFAULT_AERO
    profile: str = DEFAULT_PROFILE
    params: dict = field(default_factory=dict)

    def kwargs(self):
        """Keyword arguments for sim.predict / predict_many / uncertainty / aim."""
        return {"model": self.model, "aero": self.aero, "profile": self.profile, **self.params}

    def resolved_model(self):
        return self.model or load_profile(self.profile).model or "slide"

    def heading(self):
        """`model slide · aero stepanek · profile rig` (then any --set override, `· mu=0.5`): what
        every prediction shown was made with."""
        model = self.resolved_model()
        if model == "essay":
            return "model essay (the essay's program and constants; profile and aero do not apply)"
        overrides = "".join(f" · {name}={value:g}" for name, value in self.params.items())
        return f"model {model} · aero {self.aero} · profile {self.profile}{overrides}"

    def spin_heading(self, spin_hz):
        """`-10 Hz backspin · model slide · aero stepanek · profile rig`."""
        return f"{spin_hz:+g} Hz {sense(spin_hz)} · {self.heading()}"
