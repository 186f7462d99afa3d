"""The dual-arm robot with its load (docs/model.md): plain numpy, nothing here knows FMI.

Import what you need from its modules; the package itself imports none of them, so a user of
one module (the trajectory uses only ``plant.kinematics``) loads nothing else:

=================  ===========================================================================
``parameters``     :class:`~plant.parameters.PlantParameters`, the frozen, checked parameters
``validate``       the parameter rules as data (``Rule``, one message a kind), each error
                   naming the value
``kinematics``     one arm's tip position, tip Jacobian and J' q'; the arm bases (Eq. 1)
``arm``            :class:`~plant.arm.TwoLinkArm`: one arm's M, C, J, J' q' (appendix ii)
``dynamics``       Eq. 3 with the implicit interaction forces of Eqs. 4-11 (the hot path and
                   its readable twins ``inertia``, ``coriolis``, ``jacobian_transpose``)
``noise``          the joint noise torque T_d(t): Philox4x64-10 and Box-Muller, the C twin's bits
``segments``       where a step is split (noise intervals, the load-mass change)
``integrators``    classical RK4 with a warm start threaded through
``native``         the plant compiled from ``native.c`` (the C model of the FMUs, its layouts)
``layout``         the twins' memory layouts and their generated C headers
``compiled``       loading a module's compiled twin (shared with ``controller``'s)
``model``          :class:`~plant.model.DualArmModel`: a step takes the time and the
                   :class:`~plant.model.PlantState` and returns the new state
=================  ===========================================================================
"""
