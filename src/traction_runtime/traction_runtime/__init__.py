"""The node runtime: what makes each traction package a ROS 2 node, and nothing of the physics.

=================  =======================================================================================
module             what it holds
=================  =======================================================================================
``lifecycle``      :class:`~traction_runtime.lifecycle.ManagedNode`, the managed (lifecycle) base class of
                   every node, its transition semantics, parameters, diagnostics and faults
``follow``         :class:`~traction_runtime.follow.Follower` (a reader that matches what its publishers
                   offer) and :class:`~traction_runtime.follow.Decode` (who builds its messages)
``spin``           a node process's ``main()`` (:func:`~traction_runtime.spin.spin_managed`), composition on
                   executors (:func:`~traction_runtime.spin.spin_composed`), delivery at shutdown
``executor``       the executor every node spins (``$TRACTION_EXECUTOR``)
``logger``         the node logger without rclpy's per-message source lookup
``supervision``    stop signals, exit codes and parent-death for child processes (no ROS)
``findings``       what ``/diagnostics`` says: :class:`~traction_runtime.findings.Finding` and its level
``authority``      the one-command-source rule (:class:`~traction_runtime.authority.CommandAuthority`)
``timebase``       float seconds inside, integer nanoseconds at every I/O boundary
``validation``     the checks of a parameter value, with the message every package gives
``strict_json``    JSON for other programs: non-finite floats written as ``null``
=================  =======================================================================================

``supervision``, ``findings``, ``authority``, ``timebase``, ``validation`` and ``strict_json`` import no
ROS, so a numerical core may use them. The error tree is :mod:`traction_contract.errors`, below this package.
"""

from __future__ import annotations

__version__ = "0.1.0"
