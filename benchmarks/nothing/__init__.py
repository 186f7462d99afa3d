"""A model that computes nothing, with a C twin: the floor of a step the FMU's entry point takes
itself (``trivial_slave.py``)."""
