"""FMI units: loading an FMU with fmpy, its C functions for the loop, its log, FMI status names."""
