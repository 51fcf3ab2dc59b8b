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

The node graph on top of it (``docs/paddle_foot.md``): :mod:`.topics` (names, types, layout), :mod:`.config`
(the params file as the nodes read it), :mod:`.bag_io` (a run as bag messages and back, by stamp),
:mod:`.analysis` (metrics.json and figures of a run or a bag); the nodes are
``sim_nodes/paddle_foot_plant.py`` and ``hadamard_contact_ros/nodes/icem_controller.py``, the runner
``hadamard_contact_ros/experiment/paddle_foot.py``.
"""
