"""Plant simulator node of the hybrid test bed (thesis Ch. 2-3).

``ros2 run lambda_plant_sim plant_sim`` runs :class:`lambda_plant_sim.plant_sim_node.PlantSimNode`,
a thin ROS layer over :class:`lambda_model.plant.HybridPlant`.  Modes: real time (wall timer),
accelerated (``accelerated:=true rate_factor:=N``, publishes ``/clock``; run the graph with
``use_sim_time:=true``) and lock-step (``lockstep:=true``, no timer; call ``node.advance(n)``
from a test to step ``n`` publication periods without waiting).  See the node module for the
parameters, topics and safety behaviour.
"""
