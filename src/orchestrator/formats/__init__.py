"""Exchange formats beyond the scenario file: SSP export."""
