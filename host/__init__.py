"""spinrig.host."""
