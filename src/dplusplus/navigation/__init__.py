"""The one navigation loop and what it runs: a navigator (the robot's mind) against a body.

* :mod:`.navigator`: :class:`~.navigator.Navigator`, the knowledge, the clearance layer,
  the planner and the cycle log (:mod:`.log`).
* :mod:`.body`: the :class:`~.body.Body` protocol (sense, execute a move, wait), its
  answers (:class:`~.body.Sensed`, :class:`~.body.Outcome`, :class:`~.body.Account`) and
  the move check.
* :mod:`.loop`: :class:`~.loop.Navigation`, the loop, which owns the run's status.
* :mod:`.result`: :class:`~.result.NavResult`, the one result type.
* :mod:`.frames` and :mod:`.control`: what observers get (a frame per cycle, a read-only
  view) and the queue of commands they send, drained between cycles.

The bodies live above: the simulated grid world in :mod:`dplusplus.simulation`, the robot
over the link (which a MuJoCo body in process answers too) in :mod:`dplusplus.system`.
"""
