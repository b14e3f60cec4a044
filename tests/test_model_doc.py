"""docs/MODEL.md and the code's defaults agree: every solver and model
number MODEL.md states is read from its text and compared with config.py
(SimConfig, SimParams, PUSH_FORCE_RATIO, GROUND_TORQUE) and the paper
preset, so the document and the code cannot drift apart again."""

from __future__ import annotations

import math
import os
import re

import pytest

from jaxtransport.config import GROUND_TORQUE, MASS_PER_ROBOT, PUSH_FORCE_RATIO, SimConfig, default_params
from jaxtransport.evolution.engine import PRESETS

DOC = open(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "MODEL.md")).read()
P = default_params()
PAPER = PRESETS["paper"]


def numbers(pattern: str) -> tuple[float, ...]:
    m = re.search(pattern, DOC, re.S)
    assert m, f"MODEL.md no longer states {pattern!r}"
    return tuple(float(x) for x in m.groups())


CASES = [
    (r"\| control step \| ([\d.]+) s \|", (float(P.dt),)),
    (r"disc, radius ([\d.]+) m, mass ([\d.]+) kg, wheel base ([\d.]+) m, max wheel speed ([\d.]+) m/s",
     (float(P.robot_radius), float(P.robot_mass), float(P.wheel_base), float(P.v_max))),
    (r"cuboid ([\d.]+) x ([\d.]+) m footprint \(6 cm high\), ([\d.]+) kg",
     (float(P.obj_length), float(P.obj_width), float(P.obj_mass))),
    (r"coefficient mu_o = ([\d.]+)", (float(P.mu_object),)),
    (r"inelastic \(restitution 0\), contact friction ([\d.]+)", (float(P.mu_contact),)),
    (r"evaluation: ([\d.]+) m square with walls", (2 * float(P.arena_half),)),
    (r"\| physics substeps \| (\d+) per control step \(([\d.]+) ms each\), (\d+) solver passes per substep",
     (SimConfig.substeps, 1000 * float(P.dt) / SimConfig.substeps, SimConfig.iterations)),
    (r"Solver budget \(C\): (\d+) substeps \(([\d.]+) ms\) x (\d+) passes",
     (SimConfig.substeps, 1000 * float(P.dt) / SimConfig.substeps, SimConfig.iterations)),
    (r"Default F_r = ([\d.]+)\*mu_o\*g \(([\d.]+) N at mu_o = ([\d.]+)\)",
     (PUSH_FORCE_RATIO, float(P.push_force), float(P.mu_object))),
    (r"masses\s+N\*(\d+) g and N\*([\d.]+) g", (1000 * MASS_PER_ROBOT[0], 1000 * MASS_PER_ROBOT[1])),
    (r"falling linearly to 0 at ([\d.]+) m \(C\); sees the object, other robots and walls; noise uniform \+-([\d.]+)",
     (float(P.ir_range), float(P.ir_noise))),
    (r"thirds of a (\d+) deg horizontal field of view", (math.degrees(float(P.camera_fov)),)),
    (r"object only \(C\); noise uniform \+-([\d.]+)", (float(P.camera_noise),)),
    (r"divided by v_max\*([\d.]+) s, noise uniform \+-([\d.]+) \(S\)", (float(P.dt), float(P.flow_noise))),
    (r"multiplied by \(1 \+ U\[-([\d.]+), ([\d.]+)\]\)", (float(P.motor_noise), float(P.motor_noise))),
    (r"c = 1/sqrt\(2 \+ 2 sqrt 2\) = ([\d.]+)", (GROUND_TORQUE,)),
    (r"population (\d+); each generation: the (\d+) best kept unchanged", (PAPER.population, PAPER.n_elite)),
    (r"selection from the (\d+) best", (PAPER.n_parents,)),
    (r"probability ([\d.]+), uniform crossover", (PAPER.crossover,)),
    (r"each gene with probability ([\d.]+) gets N\(0, ([\d.]+)\) noise", (PAPER.mutation_rate, PAPER.mutation_sigma)),
    (r"E = (\d+) trials of (\d+) steps \((\d+) s\), ended early once the object\s+is (\d+) m from its start",
     (PAPER.trials, PAPER.steps, round(PAPER.steps * float(P.dt)), PAPER.success_distance)),
    (r"- (\d+) independently seeded runs x (\d+) generations", (PAPER.runs, PAPER.generations)),
]


@pytest.mark.parametrize("pattern,want", CASES, ids=[c[0][:40] for c in CASES])
def test_model_doc_states_the_code_defaults(pattern, want):
    got = numbers(pattern)
    assert got == pytest.approx(want, rel=2e-3, abs=2e-3), f"MODEL.md says {got}, the code {want}"
