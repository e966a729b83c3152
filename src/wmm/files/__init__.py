"""The foundation every layer may use: strict TOML reading, atomic file writes, bundled data.

- :mod:`wmm.files.tomlfile`: one strict TOML reader (unknown keys, wrong types: InputError);
- :mod:`wmm.files.atomic`: write to a temporary file, then rename (no half-written file);
- :mod:`wmm.files.data`: where the bundled URDF, parameters and robot descriptions live.

May import only :mod:`wmm.errors` (docs/architecture.md).
"""
