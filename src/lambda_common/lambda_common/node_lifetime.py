"""A node's rcl resources are freed when the code says so, never by the garbage collector.

rclpy frees an ``rcl_node_t`` (``rcl_node_fini``, and with the last node of a context the DDS
participant: Fast DDS' ``destroy_participant``) when the last C++ object holding it goes away.
``Node.destroy_node()`` drops the node's own handle and its publishers, subscriptions, services,
timers, but three cases leave the rcl node to the cyclic garbage collector:

* a ``LifecycleNode``'s state machine holds its own reference to the node (rclpy 7, Jazzy);
  ``destroy_node`` does not destroy it, so the node and its participant live on until a GC pass
  frees the node's reference cycles;
* an entity made directly on ``node.handle`` (``lambda_common.latest.LatestInput``'s polled
  subscription: no executor may see it) is in none of the node's lists, so ``destroy_node``
  leaves it, and with it the rcl node, alive;
* a node whose ``__init__`` raised after ``Node.__init__`` made the handle (a parameter that
  fails validation, a file that does not load) is never destroyed by anyone.

The collector then runs ``rcl_node_fini`` on whatever thread allocates at that moment, possibly
while an executor or another participant of the process is busy: the test suite once hung
forever with Fast DDS spinning in ``DomainParticipant::set_listener`` inside such a
``destroy_participant`` while its ``dds.asyn`` thread waited in ``EDPSimplePUBListener``.

:func:`explicit_lifetime` (a class decorator for every node class) closes these cases (with
:func:`own` for the bare entities), :func:`make` the last one for a class without it
(``rclpy.node.Node`` itself); :func:`release` frees what is left of any node, complete or
half-built; :func:`is_released` says whether anything rcl of a node is still alive.
"""

from __future__ import annotations

import functools

__all__ = ["explicit_lifetime", "is_released", "make", "own", "release"]

_OWNED = "_lambda_owned_rcl"  # the node attribute listing what own() gave it


def _alive(destroyable) -> bool:
    """Return whether the destruction of an rclpy C++ object (a node handle, a state machine) is not yet requested."""
    from rclpy.exceptions import InvalidHandle

    try:
        with destroyable:
            return True
    except InvalidHandle:
        return False


def _handle(node):
    return node.__dict__.get("_Node__node")  # rclpy.node.Node's private handle; absent until made


def own(node, entity) -> None:
    """Make ``entity`` (an rclpy C++ object made on ``node.handle``, e.g. a bare subscription) go with the node.

    :func:`release` (so a decorated class' ``destroy_node``) destroys it before the node handle.
    """
    node.__dict__.setdefault(_OWNED, []).append(entity)


def _holders(node) -> list:
    """Return the rclpy C++ objects of ``node`` that hold its ``rcl_node_t``, beyond its entity lists."""
    out = list(node.__dict__.get(_OWNED, ()))
    machine = node.__dict__.get("_state_machine")
    if machine is not None:
        out.append(machine)
    handle = _handle(node)
    if handle is not None:
        out.append(handle)
    return out


def is_released(node) -> bool:
    """Whether nothing of ``node`` still holds its ``rcl_node_t`` (handle, state machine, owned entities)."""
    return not any(_alive(h) for h in _holders(node))


def release(node) -> None:
    """Free every rcl resource of ``node`` now (idempotent; safe on a node whose ``__init__`` failed).

    Runs rclpy's ``Node.destroy_node`` if the handle is still alive (not the subclass' override: that
    is the caller's business), then destroys what :func:`own` gave the node, a lifecycle node's
    state machine and the handle.  A half-built node whose ``Node.destroy_node`` stops on a missing
    attribute still has its handle destroyed: the entities it made are destroyed before that step.
    """
    from rclpy.node import Node

    handle = _handle(node)
    if handle is not None and _alive(handle):
        try:
            Node.destroy_node(node)
        except Exception:  # half-built: Node.__init__ stopped before its last attributes
            pass
    for holder in _holders(node):  # owned entities, the state machine, then the handle
        if _alive(holder):
            holder.destroy_when_not_in_use()


def explicit_lifetime(cls):
    """Class decorator for node classes: nothing of the node is ever left to the garbage collector.

    * ``__init__`` raising (in the class' own code or in ``Node.__init__``): the class'
      ``destroy_node`` runs on the half-built node (its own clean-up: timers, CAN buses, threads
      made so far), then :func:`release`; the original exception propagates (a failure of that
      clean-up is added to it as a note).
    * ``destroy_node`` ends with :func:`release`, also when the class' own ``destroy_node``
      raises (the exception propagates): a lifecycle node's state machine and what :func:`own`
      gave the node go with it.

    The class' ``destroy_node`` must tolerate a half-built node (attributes not yet set).
    """
    init, destroy = cls.__init__, cls.destroy_node

    @functools.wraps(init)
    def init_or_release(self, *args, **kwargs):
        try:
            init(self, *args, **kwargs)
        except BaseException as exc:
            try:
                if "_type_description_service" in self.__dict__:  # Node.__init__ completed: the class' own part
                    destroy(self)
            except Exception as cleanup:
                exc.add_note(f"destroying the half-built {cls.__name__} also failed: {cleanup!r}")
            finally:
                release(self)
            raise

    @functools.wraps(destroy)
    def destroy_then_release(self):
        try:
            return destroy(self)
        finally:
            release(self)

    cls.__init__ = init_or_release
    cls.destroy_node = destroy_then_release
    return cls


def make(cls, *args, **kwargs):
    """Construct ``cls(*args, **kwargs)``; if its ``__init__`` raises, :func:`release` the half-built node first.

    For node classes without :func:`explicit_lifetime` (``rclpy.node.Node``, ``rclpy.create_node``'s
    plain nodes): ``make(Node, "monitor", context=ctx)``.
    """
    node = cls.__new__(cls)
    try:
        node.__init__(*args, **kwargs)
    except BaseException:
        release(node)
        raise
    return node
