"""Configuration: scenario and mission files (TOML) read into the objects they describe.

Every key is declared once, next to the object it configures (:mod:`pgr.library.params`); the parsers, ``pgr
scenarios keys`` and the key tables of docs/scenarios.md and docs/missions.md are derived from those declarations."""
