"""spinrig.sim."""
