"""Vehicles for the MAVLink tests: scripted ArduCopter and PX4 behind the Link seam
(``ardupilot``, ``px4``), and MAVSDK's autopilot in its own process (``mavsdk_peer`` starts
``mavsdk_vehicle``)."""
