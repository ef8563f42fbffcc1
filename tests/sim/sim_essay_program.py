"""The essay's Appendix 2 program, transcribed step for step (indentation restored), as a test oracle.

Differences from the printed program are only what running it needs: the spin sense is a
parameter instead of input(), the constants the min/max recipe changes are parameters, the
shared `Velocity` global is a one-element list, and 0 Hz takes the limit C_L = 0, C_D = 0.55
(the printed program divides by zero there). Slow on purpose: 2 x ~45 000 steps of h = 1e-5 s.
"""

import math
from array import array


def run(
    spin_abs,
    topspin,
    Mass=0.057,
    Radius=0.0325,
    VerticalDistance=1.000,
    CoefficientofRestitution=0.604,
    CoefficientofFriction=0.654,
):
    """(x at the first bounce, the program's printed distance) for |spin| = spin_abs Hz."""
    AirDensity = 1.146
    HorizontalVelocity = 5
    VerticalVelocity = 0
    HorizontalDistance = 0
    g = 9.81
    Constant = (AirDensity * math.pi * Radius * Radius) / (2 * Mass)
    k = 2 / 3
    StepLength = 0.00001
    Velocity = [math.sqrt(VerticalVelocity * VerticalVelocity) + math.sqrt(HorizontalVelocity * HorizontalVelocity)]

    def AccelerationFunctionTopSpinY(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient):
        return (
            -1
            * Constant
            * Velocity[0]
            * ((LiftCoefficient * HorizontalVelocity) + (DragCoefficient * VerticalVelocity))
        ) - g

    def AccelerationFunctionTopSpinX(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient):
        return Constant * Velocity[0] * ((LiftCoefficient * VerticalVelocity) - (DragCoefficient * HorizontalVelocity))

    def AccelerationFunctionBackSpinY(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient):
        return (
            Constant * Velocity[0] * ((LiftCoefficient * HorizontalVelocity) - (DragCoefficient * VerticalVelocity))
        ) - g

    def AccelerationFunctionBackSpinX(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient):
        return (
            -1
            * Constant
            * Velocity[0]
            * ((LiftCoefficient * VerticalVelocity) + (DragCoefficient * HorizontalVelocity))
        )

    def RungeKutta(f, vertical):
        def step(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient):
            h = StepLength
            k1 = f(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient)
            k2 = f((HorizontalVelocity + (h / 2)), (VerticalVelocity + (h / 2) * k1), LiftCoefficient, DragCoefficient)
            k3 = f((HorizontalVelocity + (h / 2)), (VerticalVelocity + (h / 2) * k2), LiftCoefficient, DragCoefficient)
            k4 = f((HorizontalVelocity + h), (VerticalVelocity + (h * k3)), LiftCoefficient, DragCoefficient)
            return (VerticalVelocity if vertical else HorizontalVelocity) + (
                (1 / 6) * (k1 + (2 * k2) + (2 * k3) + k4) * h
            )

        return step

    RungeKuttaTopSpinVertical = RungeKutta(AccelerationFunctionTopSpinY, True)
    RungeKuttaTopSpinHorizontal = RungeKutta(AccelerationFunctionTopSpinX, False)
    RungeKuttaBackSpinVertical = RungeKutta(AccelerationFunctionBackSpinY, True)
    RungeKuttaBackSpinHorizontal = RungeKutta(AccelerationFunctionBackSpinX, False)

    HorizontalVelocityList = array("d", [])
    VerticalVelocityList = array("d", [])
    VerticalDistanceList = array("d", [])
    HorizontalDistanceList = array("d", [])
    AngularVelocity = 2 * math.pi * spin_abs
    TangentialSpeed = abs(AngularVelocity) * Radius

    def loop(VerticalDistance, HorizontalDistance, VerticalVelocity, HorizontalVelocity, vertical, horizontal, typo):
        while VerticalDistance > 0:
            u = StepLength
            VerticalDistanceList.append(VerticalDistance)
            HorizontalDistanceList.append(HorizontalDistance)
            VerticalVelocityList.append(VerticalVelocity)
            HorizontalVelocityList.append(HorizontalVelocity)
            VerticalDistance = VerticalDistance + (VerticalVelocity * u)
            HorizontalDistance = HorizontalDistance + (HorizontalVelocity * u)
            Velocity[0] = math.sqrt(VerticalVelocity * VerticalVelocity) + math.sqrt(
                HorizontalVelocity * HorizontalVelocity
            )
            if TangentialSpeed == 0:
                DragCoefficient, LiftCoefficient = 0.55, 0.0
            else:
                DragCoefficient = 0.55 + 1 / (pow((22.5 + (4.2 * (pow((Velocity[0] / TangentialSpeed), 2.5)))), 0.4))
                LiftCoefficient = (
                    1 / (2 * (Velocity[0] / TangentialSpeed)) if typo else 1 / (2 + (Velocity[0] / TangentialSpeed))
                )
            VerticalVelocity = vertical(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient)
            HorizontalVelocity = horizontal(HorizontalVelocity, VerticalVelocity, LiftCoefficient, DragCoefficient)

    if topspin:
        loop(
            VerticalDistance,
            HorizontalDistance,
            VerticalVelocity,
            HorizontalVelocity,
            RungeKuttaTopSpinVertical,
            RungeKuttaTopSpinHorizontal,
            False,
        )
    else:
        loop(
            VerticalDistance,
            HorizontalDistance,
            VerticalVelocity,
            HorizontalVelocity,
            RungeKuttaBackSpinVertical,
            RungeKuttaBackSpinHorizontal,
            False,
        )
    VerticalVelocity = VerticalVelocityList[-1]
    HorizontalVelocity = HorizontalVelocityList[-1]
    VerticalDistance = VerticalDistanceList[-1]
    HorizontalDistance = HorizontalDistanceList[-1]
    first_bounce = HorizontalDistance

    BounceDuration = 0.004
    e, mu = CoefficientofRestitution, CoefficientofFriction
    VerticalVelocity = -e * VerticalVelocity
    if not topspin:
        HorizontalVelocity = HorizontalVelocity + (mu * ((-VerticalVelocity * (e + 1)) + (g * BounceDuration)))
        AngularVelocity = AngularVelocity + (
            ((mu / (k * Radius)) * (-VerticalVelocity * (e + 1))) + (g * BounceDuration)
        )
    elif HorizontalVelocity > TangentialSpeed:
        HorizontalVelocityNext = HorizontalVelocity + (mu * ((-VerticalVelocity * (e + 1)) + (g * BounceDuration)))
        AngularVelocityNext = AngularVelocity + (
            ((mu / (k * Radius)) * (-VerticalVelocity * (e + 1))) + (g * BounceDuration)
        )
        if HorizontalVelocityNext < TangentialSpeed:
            HorizontalVelocity = (HorizontalVelocity - (k * Radius * AngularVelocity)) / (1 - k)
            AngularVelocity = Radius * ((HorizontalVelocity - (k * Radius * AngularVelocity)) / (1 - k))
        else:
            HorizontalVelocity = HorizontalVelocityNext
            AngularVelocity = AngularVelocityNext
    else:
        raise NotImplementedError("v_x < R omega at the bounce: not reached by the essay's spins")

    if AngularVelocity < 0 and topspin:
        loop(
            VerticalDistance,
            HorizontalDistance,
            VerticalVelocity,
            HorizontalVelocity,
            RungeKuttaBackSpinVertical,
            RungeKuttaBackSpinHorizontal,
            True,
        )
    elif AngularVelocity > 0 and topspin:
        loop(
            VerticalDistance,
            HorizontalDistance,
            VerticalVelocity,
            HorizontalVelocity,
            RungeKuttaTopSpinVertical,
            RungeKuttaTopSpinHorizontal,
            False,
        )
    elif AngularVelocity > 0:
        loop(
            VerticalDistance,
            HorizontalDistance,
            VerticalVelocity,
            HorizontalVelocity,
            RungeKuttaBackSpinVertical,
            RungeKuttaBackSpinHorizontal,
            False,
        )
    else:
        loop(
            VerticalDistance,
            HorizontalDistance,
            VerticalVelocity,
            HorizontalVelocity,
            RungeKuttaTopSpinVertical,
            RungeKuttaTopSpinHorizontal,
            False,
        )
    return first_bounce, HorizontalDistanceList[-1]
