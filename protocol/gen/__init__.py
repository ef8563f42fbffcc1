"""Build-time generators: spec.toml -> C header, Python tables, PROTOCOL.md, conformance vectors."""
