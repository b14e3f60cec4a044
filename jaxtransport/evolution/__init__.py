"""Evolution (MODEL.md section 4), the pure core: the paper's GA (``ga``), an
optax evolution strategy (``es``), both behind the ``Strategy`` protocol
(``strategy``), and generations as compiled programs (``engine``). Run
directories, checkpoints and resume are the output layer's
(:mod:`jaxtransport.io.rundir`, the driver :mod:`jaxtransport.io.driver`)."""
