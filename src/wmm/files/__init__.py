"""The foundation every layer may use: strict TOML reading, atomic file writes, bundled data.

- :mod:`wmm.files.tomlfile`: one strict TOML reader (unknown keys, wrong types, oversized or
  non-UTF-8 files: InputError), and what counts as a number;
- :mod:`wmm.files.paths`: user-given paths named at all; output folders and files writable,
  checked before any work;
- :mod:`wmm.files.atomic`: write to a temporary file, then rename (no half-written file; a
  failed write is an OutputError naming the file);
- :mod:`wmm.files.data`: where the bundled URDF, parameters and robot descriptions live.

May import only :mod:`wmm.errors` (docs/architecture.md).
"""
