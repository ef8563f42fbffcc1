"""The bounce on a hard court: `slide`, `roll` (Brody; Garwin) and `grip` (Cross 2002) laws.

Instantaneous in position; impulses per unit mass. With r_omega = R omega (omega > 0 topspin)
the contact-point slip is u = v_x - R omega. Floats or numpy arrays.

    J_n = (1 + e_y)|v_y1| + g contact_time,   v_y2 = e_y |v_y1|,   J_f = mu J_n,   s = sign(u1)
    sliding throughout:  v_x2 = v_x1 - s J_f,   R omega2 = R omega1 + s J_f / k

References: H. Brody, "That's how the ball bounces", Phys. Teach. 22 (1984) 494; R. Garwin,
"Kinematics of an ultraelastic rough ball", Am. J. Phys. 37 (1969) 88; R. Cross, "Grip-slip
behavior of a bouncing ball", Am. J. Phys. 70 (2002) 1093.
"""

from spinrig.sim.lanes import select, sign

MODELS = ("slide", "roll", "grip")


def impulses(vy1, mu, e_y, g, contact_time):
    """(v_y2, J_f): the rebound speed and the friction impulse available during the contact."""
    speed_in = abs(vy1)
    return e_y * speed_in, mu * ((1.0 + e_y) * speed_in + g * contact_time)


def slide(vx1, vy1, r_omega1, *, mu, e_y, k, g, contact_time, e_x=0.0):
    """Friction acts for the whole contact (the essay's final "the ball does not roll").

    Not physical when the slip would reverse (|u1| < J_f (1 + 1/k)): friction keeps pushing
    after the contact point has stopped, and for |u1| < J_f (1 + 1/k) / 2 the ball even gains
    energy (at 0 Hz with the essay's constants, horizontal + rotational kinetic energy goes from
    11.5 to 15.4 J/kg). Kept because it is the essay's model and it fits the rig's data.
    """
    vy2, jf = impulses(vy1, mu, e_y, g, contact_time)
    s = sign(vx1 - r_omega1)
    return vx1 - s * jf, vy2, r_omega1 + s * jf / k


def grip(vx1, vy1, r_omega1, *, mu, e_y, k, g, contact_time, e_x=0.0):
    """Slides while friction can, else grips and leaves with the slip u2 = -e_x u1 (Cross 2002).

    Gripping takes the impulse J = (1 + e_x)|u1| / (1 + 1/k); when J > J_f the ball slides
    throughout, so the law is continuous at |u1| = J_f (1 + 1/k) / (1 + e_x). Gripping gives
        v_x2    = ((1 - k e_x) v_x1 + k (1 + e_x) R omega1) / (1 + k)
        R omega2 = ((1 + e_x) v_x1 + (k - e_x) R omega1) / (1 + k)
    which conserves the angular momentum about the contact point, v_x + k R omega.
    """
    slid = slide(vx1, vy1, r_omega1, mu=mu, e_y=e_y, k=k, g=g, contact_time=contact_time)
    jf = impulses(vy1, mu, e_y, g, contact_time)[1]
    slides = abs(vx1 - r_omega1) * (1.0 + e_x) > jf * (1.0 + 1.0 / k)
    vx2 = ((1.0 - k * e_x) * vx1 + k * (1.0 + e_x) * r_omega1) / (1.0 + k)
    r_omega2 = ((1.0 + e_x) * vx1 + (k - e_x) * r_omega1) / (1.0 + k)
    return select(slides, slid[0], vx2), slid[1], select(slides, slid[2], r_omega2)


def roll(vx1, vy1, r_omega1, *, mu, e_y, k, g, contact_time, e_x=0.0):
    """Slides until the contact point stops, then rolls (Brody): `grip` with e_x = 0, ending at
    v_x2 = R omega2 = (v_x1 + k R omega1) / (1 + k) unless |u1| > J_f (1 + 1/k)."""
    return grip(vx1, vy1, r_omega1, mu=mu, e_y=e_y, k=k, g=g, contact_time=contact_time, e_x=0.0)


LAWS = {"slide": slide, "roll": roll, "grip": grip}
