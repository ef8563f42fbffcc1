"""spinrig.host.cli: the `rig` command line (the only layer that knows click)."""
