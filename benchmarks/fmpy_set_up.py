"""What setting up FMUs in fmpy costs: bench_cosim.py runs it in its own process and in fresh ones.

    python benchmarks/fmpy_set_up.py FMI ROUNDS FOLDER IDENTIFIER TOKEN [FOLDER IDENTIFIER TOKEN ...]

The FMUs are given extracted (FOLDER, fmpy.extract's) with their modelIdentifier and token (guid,
instantiationToken) read beforehand, so nothing of that is timed. A round sets every FMU up in
turn and takes two figures of each, in seconds:

- load: fmpy's ``FMU2Slave(...)`` / ``FMU3Slave(...)``, which dlopens the binary and binds every
  FMI function of the version with ctypes (its ``_loadFunctions``, by ``inspect``);
- set-up: fmpy's ``instantiate()`` through ``exitInitializationMode()`` (FMI 2.0:
  ``fmi2Instantiate``, ``fmi2SetupExperiment``, ``fmi2EnterInitializationMode``,
  ``fmi2ExitInitializationMode``; FMI 3.0: ``fmi3InstantiateCoSimulation``,
  ``fmi3EnterInitializationMode``, ``fmi3ExitInitializationMode``), the inputs at their start values.

After a round every instance is terminated and freed (fmpy's ``freeInstance`` unloads the binary
too). The script prints one JSON object: ``first``, the first round's per-FMU (load, set-up), the
figure of a fresh process (it imports only fmpy before); ``rounds``, the per-FMU (load, set-up) of
ROUNDS more rounds. Nothing of the project is imported here: in a fresh process the FMUs import
their own.
"""
from __future__ import annotations

import json
import sys
import time
from typing import Sequence


def set_up_rounds(fmi: int, fmus: Sequence[tuple[str, str, str]], rounds: int) -> list[list[tuple[float, float]]]:
    """``rounds`` rounds of setting up the extracted ``fmus`` ((folder, identifier, token) each):
    per round, per FMU, (load, set-up) in seconds (see the module's docstring)."""
    if fmi == 2:
        from fmpy.fmi2 import FMU2Slave as Slave
    else:
        from fmpy.fmi3 import FMU3Slave as Slave
    clock = time.perf_counter
    out = []
    for _ in range(rounds):
        figures, instances = [], []
        for folder, identifier, token in fmus:
            started = clock()
            fmu = Slave(guid=token, unzipDirectory=folder, modelIdentifier=identifier, instanceName=identifier)
            loaded = clock()
            fmu.instantiate()
            if fmi == 2:
                fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            figures.append((loaded - started, clock() - loaded))
            instances.append(fmu)
        for fmu in instances:
            fmu.terminate()
            fmu.freeInstance()
        out.append(figures)
    return out


def main(argv: Sequence[str]) -> None:
    fmi, rounds, rest = int(argv[0]), int(argv[1]), list(argv[2:])
    if fmi not in (2, 3) or rounds < 0 or not rest or len(rest) % 3:
        raise SystemExit(__doc__.splitlines()[2].strip())
    fmus = [tuple(rest[i:i + 3]) for i in range(0, len(rest), 3)]
    first, *more = set_up_rounds(fmi, fmus, rounds + 1)
    print(json.dumps({"first": first, "rounds": more}))


if __name__ == "__main__":
    main(sys.argv[1:])
