"""The ICEM paddle foot (paper section III; docs/design.md, "Paddle foot"), ROS-free.

A step uses :mod:`.params`, :mod:`.geometry` (corners, H4 modes, centre of pressure), :mod:`.terrain`,
:mod:`.ground`, :mod:`.walking` (LIPM pattern), :mod:`.dynamics` (``FootPlant``) and :mod:`.controller`
(``IcemController``); :mod:`.simulate` runs both feet in lockstep order. :mod:`.metrics`, :mod:`.figures`,
:mod:`.analysis` and :mod:`.offline` turn runs into metrics, figures and the offline command's outputs;
:mod:`.topics`, :mod:`.config` and :mod:`.bag_io` are what the node graph (docs/paddle_foot.md) shares.
"""
