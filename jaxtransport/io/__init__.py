"""The output layer's run directories: format, checkpoints, resume, genotype
sources for ``--init-from`` and the evolution driver (:mod:`jaxtransport.io.rundir`)."""
