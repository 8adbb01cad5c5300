"""The survey mission of Section 1.1: visit every monitoring pipe in a planned order and stop beside
each at a precise pose, localised by EKF-SLAM (:mod:`.survey`)."""
