"""Everything vibrobox writes to disk: atomic file and directory writes that follow the user's
umask (:mod:`~vibrobox.io.atomic`), a run's output directory (:mod:`~vibrobox.io.writers`) and
the VTK snapshots (:mod:`~vibrobox.io.vtk`)."""
