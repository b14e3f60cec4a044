"""The paper's genetic algorithm, run as compiled programs (MODEL.md section 4)."""
