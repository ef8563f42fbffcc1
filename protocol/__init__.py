"""spinrig.protocol."""
