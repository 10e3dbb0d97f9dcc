"""Missions above the traversal: exploring and mapping a closed network the robot has never
seen (:mod:`~piratenav.missions.explore`, :mod:`~piratenav.missions.mapping`), through only
what it senses (:mod:`~piratenav.missions.robot_view`)."""
