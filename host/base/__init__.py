"""spinrig.host.base: what every host layer shares (errors, units, time stamps, text): imports no other layer."""
