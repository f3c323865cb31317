"""Everything that talks to or prepares for a drone: the link (``link``), mission items per
autopilot (``layout``), ground-station files (``files``), the mission protocol with readback
(``mission_protocol``, ``readback``), the readiness probe (``probe``), fleet uploads (``fleet``)
and the one release path (``release``)."""
