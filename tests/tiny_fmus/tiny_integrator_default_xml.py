"""Tiny test slave: the integrator with pythonfmu's default modelDescription.

pythonfmu lists the output x without a ``dependencies`` attribute, which FMI 2.0 reads as
"x depends directly on all inputs", although it does not.
"""

from pythonfmu import Fmi2Slave

from tiny_integrator import TinyIntegrator


class TinyIntegratorDefaultXml(TinyIntegrator):

    def to_xml(self, model_options=dict()):
        return Fmi2Slave.to_xml(self, model_options)
