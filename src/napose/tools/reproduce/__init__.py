"""The paper's experiment (Section V, Tables I and II), reproduced: ``napose reproduce``.

Modules: ``protocol`` (the reconstructed scene distribution and the per-trial random generator),
``methods`` (napose's methods and the peers as uniform callables), ``calibration`` (the Theorem 6
stopping tolerance matched to LHM's default accuracy), ``runner`` (trials, possibly over a process
pool, and the table statistics), ``tables`` (the published cells and the printed tables),
``figures`` (matplotlib figures and CSV files) and ``cli`` (the ``reproduce`` subcommand).
"""
