"""The landmark backend: an iSAM2 graph of planar keyframes ``X(i)`` and object landmarks
``L(j)``, data association, loop closure, place recognition; the paper's EKF beside it."""
