"""Evolution (MODEL.md section 4): the paper's GA (``ga``), an optax
evolution strategy (``es``), generations as compiled programs (``engine``,
pure), and run directories with checkpoints and resume (``rundir``, files)."""
