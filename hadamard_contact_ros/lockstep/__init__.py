"""The lockstep protocol in simulated time, free of ROS (docs/design.md, "The lockstep protocol").

Everything is keyed by step index ``k`` (from the header stamp ``k Ts``), never by arrival order:

* a plant publishes its state for step ``k`` and advances only when every input of step ``k`` is in
  (:class:`StepBarrier`); it refuses inputs for other steps and says which inputs it still waits for;
* a controller or environment answers step ``k`` once all of its inputs for ``k`` are in
  (:class:`Responder`), caches the answer, and re-publishes it when an input for an answered step comes
  again, so a plant that re-sends its state after a timeout (a late start, a lost message) only costs time.
"""

from hadamard_contact_ros.lockstep.barrier import Offer, Responder, StepBarrier
from hadamard_contact_ros.lockstep.params import LoopParams, ResponderParams

__all__ = ['LoopParams', 'Offer', 'Responder', 'ResponderParams', 'StepBarrier']
