"""Analysis of controllers over the pure core (MODEL.md sections 5 and 6):
the Fig. 2a grid and scalability (``grid``), champion selection
(``champion``), behavioural tests and events (``behaviour``, ``events``),
recorded trials (``recording``), success-rate statistics (``stats``), the
calibration checks (``calibration``) and the benchmark (``bench``).

Imports only the core (config, world, sensors, ctrnn, policies, scenarios,
rollout, fitness, evolution engine); writes no files and draws nothing.
"""
