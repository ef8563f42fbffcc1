"""Where the ball will land, for `rig spin`: the simulation's prediction, its spread and its picture."""

from dataclasses import dataclass

from spinrig.host.base.errors import SimulationRefused


@dataclass(frozen=True)
class Forecast:
    """The predicted second and first bounce at one spin, with the minmax spread of the second."""

    spin_hz: float
    distance_m: float
    first_bounce_m: float
    low_m: float
    high_m: float
    prediction: object  # the spinrig.sim Prediction (with its trajectory)

    @property
    def half_range_m(self):
        return (self.high_m - self.low_m) / 2.0

    def line(self):
        return (
            f"2nd bounce at {self.distance_m:.2f} m ± {self.half_range_m:.2f} m "
            f"(minmax {self.low_m:.2f}..{self.high_m:.2f} m), 1st bounce at {self.first_bounce_m:.2f} m"
        )


def forecast(spin_hz, sim_options):
    """Predict at `spin_hz` with the user's --model/--aero/--profile/--set (SimulationRefused if the model refuses)."""
    from spinrig import sim

    options = sim_options.kwargs()
    try:
        result = sim.predict(spin_hz, trajectory=True, **options)
        spread = sim.uncertainty(spin_hz, method="minmax", **options)
    except ValueError as exc:  # the sim's refusals are ValueErrors: the command line words them
        raise SimulationRefused(exc) from exc
    return Forecast(
        float(spin_hz),
        float(result.distance_m),
        float(result.first_bounce_m),
        float(spread.min_m),
        float(spread.max_m),
        result,
    )


def picture(result, width=72, height=12):
    from spinrig.sim.picture import render_trajectory

    return render_trajectory(result, width=width, height=height)
