"""Simulated grasp trials in pybullet (``geolang simtrial``, the paper's Table 4).

``params`` holds every number of the protocol, ``gripper`` the parallel-jaw gripper, ``execute``
one approach-close-lift, ``trial`` one scene end to end, ``table`` and ``strip`` the outputs.
"""
