"""Video measurement of a shot: ball track, bounces, spin and distance from a fixed high-speed camera."""
