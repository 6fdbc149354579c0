"""The scenario: its typed model, the YAML (or SSP) source it came from, and its checks against
the FMUs (variables, contracts, limits)."""
