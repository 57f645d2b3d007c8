"""Applications on top of the library: the command line, the door task, outputs, plots, renders,
scenes and benchmarks."""
