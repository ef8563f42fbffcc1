"""spinrig.host.experiment: campaigns on the rig: the shot log, planning, running, measuring, reports, fits."""
