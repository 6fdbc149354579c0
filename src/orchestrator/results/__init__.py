"""Results on disk: the recorders (MF4, CSV) and reading results.mf4 back."""
