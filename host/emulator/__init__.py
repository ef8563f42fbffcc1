"""spinrig.host.emulator: the emulated rig (the real firmware in simavr) as a process and as an `emu://` port."""
