"""schemas: every message and run-directory schema, typed and validated by msgspec; no I/O, no bus."""
