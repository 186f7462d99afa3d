"""The states of an adapter instance in FMI's co-simulation state machine (FMI 2.0, section
4.2.4; FMI 3.0 the same without event mode): what the base allows and does in each."""

INSTANTIATED, INITIALIZATION, STEP, TERMINATED = "Instantiated", "Initialization", "Step", "Terminated"
#: Past fmi2ExitInitializationMode: fixed parameters keep their values, tunable ones are applied
#: between steps.
INITIALIZED = frozenset((STEP, TERMINATED))
