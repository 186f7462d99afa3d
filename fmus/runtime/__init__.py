"""The runtime of the FMU adapters: the only part of ``fmus`` embedded into an FMU.

================================  ==================================================================
``variables``                     :class:`Variable`, :func:`vector`: one scalar variable, checked
``table``                         :class:`VariableTable`: a class's table, compiled for the hot paths
``model_description``             the modelDescription.xml from a class and its table
``slave``                         :class:`AdapterSlave`: FMI 2.0 and 3.0 semantics over the table and hooks
``access``                        its getters and setters, one path for every type
``phases``                        the states of an instance in FMI's state machine
``clock``                         the FMU's exact time
``store``                         the instance's values, in memory the shim serves getters from
``status``                        the bridge to the shim: the status reported, the values attached
``parameters``                    parameter variables from a library's parameter dataclass
``c_model``                       :class:`CModel`: the model's C twin an adapter declares
================================  ==================================================================
"""
from .c_model import CModel
from .parameters import parameter_variables, read_parameters
from .slave import AdapterSlave, StepDiscarded
from .store import PackedState
from .table import VariableTable
from .variables import (APPROX, BOOLEAN, CALCULATED, CONTINUOUS, DISCRETE, EXACT, FIXED, INPUT, INTEGER,
                        OUTPUT, PARAMETER, REAL, TUNABLE, Variable, base_unit, vector)

__all__ = ["AdapterSlave", "StepDiscarded", "CModel", "PackedState", "Variable", "VariableTable", "vector", "base_unit",
           "parameter_variables", "read_parameters", "REAL", "INTEGER", "BOOLEAN", "PARAMETER", "INPUT",
           "OUTPUT", "FIXED", "TUNABLE", "DISCRETE", "CONTINUOUS", "EXACT", "CALCULATED", "APPROX"]
