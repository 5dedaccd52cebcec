"""napose's tools, apart from the library: the ``napose`` command line (``napose demo``,
``napose realdata``, ``napose bench``, ``napose reproduce``; it needs ``napose[cli]``), the
benchmarks, the paper's experiment, the real data's readers, and what they share (``common``)."""
