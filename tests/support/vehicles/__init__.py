"""Vehicles for the MAVLink tests: a scripted ArduCopter (``ardupilot``) and PX4 (``px4``)
written from the firmware's own source, on the shared base of ``autopilot`` (telemetry, clock,
parameters), behind the Link seam or on a real UDP socket with lossy links and relays (``links``);
``holding`` says whether one holds a mission; and MAVSDK's autopilot in its own process
(``mavsdk_peer`` starts ``mavsdk_vehicle``), a third, independent implementation."""
