"""The output layer's files: run directories (:mod:`.rundir`, their format),
the evolution driver (:mod:`.driver`), where genotypes come from
(:mod:`.sources`), the shipped controllers and their cards
(:mod:`.controllers`), champion selection written to a run
(:mod:`.champion`), evaluation results (:mod:`.evaluation`) and stats.csv
summaries (:mod:`.summaries`)."""
