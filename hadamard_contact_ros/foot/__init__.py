"""The ICEM paddle foot (paper section III, DESIGN.md section 2), ROS-free.

Modules, in the order a step uses them:

* :mod:`.params` - parameter dataclasses: ``FootPlantParams``, ``GroundParams``, ``TerrainParams``
  (plant side), ``WalkingParams`` (both sides), ``IcemControllerParams``, ``FootMetricsParams``, and
  ``FootSimConfig`` bundling them (``FootSimConfig.from_mapping({'controller.icem': False, ...})``).
* :mod:`.geometry` - corners, H4 gap/force modes, twist, modal coordinates, centre of pressure.
* :mod:`.terrain` - patch types and the per-lane ground height (plant side only).
* :mod:`.ground` - unilateral spring-damper corner contact (never pulls).
* :mod:`.walking` - ``WalkingPattern.at(t) -> Plan``: LIPM body, footholds, swing, loads.
* :mod:`.dynamics` - ``FootPlant``: ``measure(FootState) -> FootMeasurement``, ``step(FootState,
  command) -> FootState`` (heave/roll/pitch, RK4 at 0.1 ms inside the 1 ms period).
* :mod:`.controller` - ``IcemController.step(ControllerState, FootMeasurement, FootPlan) ->
  (ControllerState, command, Diagnostics)``; ``icem=True`` ICEM, ``False`` the position baseline.
* :mod:`.simulate` - ``simulate(FootSimConfig) -> FootResult`` (both feet, lockstep order).
* :mod:`.metrics`, :mod:`.figures`, :mod:`.cli` - landing metrics, Figs. 6-8, the offline command.
"""
