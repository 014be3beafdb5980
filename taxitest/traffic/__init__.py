"""Traffic: several aircraft and ground vehicles on one airport, each aircraft under its own controller.

Parts (each its own module): pair separations from the vehicles' sizes (sizes), references re-timed with
holds (timing), the conflict check on timed references and its resolution by holds (conflicts, priority,
resolution), predictions of the others as moving obstacles (prediction), scripted ground vehicles and
apt.dat service roads (vehicles, service_roads), separation on plant states (separation) and deadlock
detection (deadlock).
"""
