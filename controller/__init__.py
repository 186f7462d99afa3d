"""The control side (docs/model.md): plain Python, nothing here knows FMI.

It uses only public modules of :mod:`plant` (the kinematics, the arm model, the parameter
checks). Import from its modules; the package imports none of them:

======================  =======================================================================
``trajectory``          the reference: approach and circular transport, joint references
``inverse_kinematics``  closed-form IK of one two-link arm and its inverse tip Jacobian
``fuzzy``               the MIMO fuzzy unit (membership, Table 1 as data, defuzzification)
``sliding_mode``        the sliding-mode law and the u_eq filter (SMC and MIMO-FSMC)
``sampled``             the sampled-data controller: output at t_k, filter over the step
``native``              the law compiled from ``native.c`` (bit for bit the Python's)
``trajectory_native``   the reference compiled from ``trajectory_native.c``
======================  =======================================================================
"""
