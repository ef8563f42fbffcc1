"""spinrig.host.device: the link to the rig (port, client, replies, the motion owner, spin-up and firing)."""
