"""``napose bench``: benchmarks of napose against its peers (OpenCV, PoseLib; ``napose[peers]``), one module per suite (not tests)."""
