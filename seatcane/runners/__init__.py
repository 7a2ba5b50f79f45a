"""The commands' runs on simulated venues — ``slam run`` (``slam_walk``), ``slam grid``
(``grid_scan``), ``nav plan`` (``nav_venue``), ``social score`` (``social_venue``) and
``demo`` (``sim_session``) — thin, on ``sim.walk`` and the stages; and what they measure
against the simulator's truth (``evaluation``). The session never imports them."""
