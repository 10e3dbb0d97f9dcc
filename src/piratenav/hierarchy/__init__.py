"""The top level of the navigation stack (§4.1, §4.4): options with subgoals over frozen
sub-policies.

* :mod:`piratenav.hierarchy.options` — the option interface (initiation, termination,
  subgoal), the scripted options, the learned ones (clamp drive, rotate, turn), and the
  registry that picks a learned policy where one ships and the scripted move elsewhere;
* :mod:`piratenav.hierarchy.traverse` — the top-level controller that walks a planned route
  (recovering by back-up/retry) and :func:`run_hierarchy`, the entry point of ``piratenav
  demo`` and ``piratenav traverse``;
* :mod:`piratenav.hierarchy.traverse_env` — ``piratenav/Traverse-v0``, the environment the
  learned top level (agent ``traverse``) trains in, the rules walker's decisions as its
  actions (``rules_action``: the demonstrations) and ``run_learned_top``, which drives a
  network with the shipped policy (imported on ``gym.make``, not here).
"""

from piratenav.hierarchy.options import (
    OPTIONS,
    BackUp,
    LearnedClampDrive,
    LearnedOption,
    LearnedRotate,
    LearnedTurn,
    Option,
    OptionContext,
    OptionSpec,
    Outcome,
    Registry,
    ScriptedDrive,
    ScriptedRotate,
    ScriptedTurn,
    Situation,
    SubPolicy,
    build_registry,
    check_turn_subgoal,
)
from piratenav.hierarchy.traverse import (
    HierarchyResult,
    OptionRun,
    TopLevel,
    run_hierarchy,
    subgoal_of,
)

__all__ = [
    "OPTIONS", "BackUp", "HierarchyResult", "LearnedClampDrive", "LearnedOption",
    "LearnedRotate", "LearnedTurn", "Option", "OptionContext", "OptionRun", "OptionSpec",
    "Outcome", "Registry", "ScriptedDrive", "ScriptedRotate", "ScriptedTurn", "Situation",
    "SubPolicy", "TopLevel", "build_registry", "check_turn_subgoal", "run_hierarchy",
    "subgoal_of",
]
