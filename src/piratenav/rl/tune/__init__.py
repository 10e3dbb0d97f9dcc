"""Population based training of a sub-policy with Ray Tune (thesis §3.6, §5.4, §6.2, app. A).

``piratenav tune AGENT`` trains a population of PPO agents side by side. Every
``perturbation_interval`` iterations (an *iteration* is one PPO rollout and update,
``ppo.n_steps · train.n_envs`` env steps, the x axis of figs. A.1–A.3) the population is compared
on the mean reward per episode, smoothed over recent episodes as RLlib's ``episode_reward_mean``
is (:data:`METRIC`); the worst quarter copies the weights and hyperparameters of a member of the
best quarter, which are then perturbed (:mod:`~piratenav.rl.tune.run`).

The search space is the agent config's ``tune.space``, Table 5.1 by default
(:mod:`~piratenav.rl.tune.space`). λ is searched over Table 5.1's [0.7, 1.2], but SB3 is given
``min(λ, 1)`` (:func:`~piratenav.rl.config.sb3_gae_lambda`, as in ``piratenav train``); both
values are in every result row.

The modules, in the order data flows:

* :mod:`~piratenav.rl.tune.space` — the searched space from the config and the edits;
* :mod:`~piratenav.rl.tune.settings` — :class:`TuneSettings` (``out/tune.json``), constants;
* :mod:`~piratenav.rl.tune.trial` — the trainable: SB3 model, reports, checkpoints, restores;
* :mod:`~piratenav.rl.tune.cluster` — the Ray it runs on (this machine or ``--address``);
* :mod:`~piratenav.rl.tune.run` — the scheduler, the driver's result log, :func:`run_tune`;
* :mod:`~piratenav.rl.tune.results` and :mod:`~piratenav.rl.tune.figure` — the outputs;
* :mod:`~piratenav.rl.tune.compare` — ``piratenav tune-compare`` (Table 6.2).

Ray is needed to tune, not to import the package (its space, outputs and comparison).
"""

from piratenav.rl.config import SB3_MAX_LAMBDA, TABLE_5_1, SearchParam, sb3_value
from piratenav.rl.tune.cluster import init_ray
from piratenav.rl.tune.compare import compare, compare_table
from piratenav.rl.tune.figure import plot_pbt
from piratenav.rl.tune.results import (
    ROW_KEYS,
    collect,
    perturbation_events,
    pick_best,
    read_history,
    trial_timelines,
)
from piratenav.rl.tune.run import HistoryCallback, TuneOutcome, prepare, run_tune
from piratenav.rl.tune.settings import (
    DEFAULT_OUT,
    EXPERIMENT_NAME,
    HISTORY_FILE,
    ITERATIONS,
    METRIC,
    PERTURBATION_INTERVAL,
    POPULATION,
    SETTINGS_FILE,
    SMOOTH_EPISODES,
    TIME_ATTR,
    TuneSettings,
    trial_run_config,
)
from piratenav.rl.tune.space import ClipToSpace, search_config, search_space
from piratenav.rl.tune.trial import (
    build_model,
    inject_fault,
    latest_checkpoint_state,
    pbt_trial,
    policy_fingerprint,
    save_run_checkpoint,
)

__all__ = [
    "DEFAULT_OUT", "EXPERIMENT_NAME", "HISTORY_FILE", "ITERATIONS", "METRIC",
    "PERTURBATION_INTERVAL", "POPULATION", "ROW_KEYS", "SB3_MAX_LAMBDA", "SETTINGS_FILE",
    "SMOOTH_EPISODES", "TABLE_5_1", "TIME_ATTR", "ClipToSpace", "HistoryCallback", "SearchParam",
    "TuneOutcome", "TuneSettings", "build_model", "collect", "compare", "compare_table",
    "init_ray", "inject_fault", "latest_checkpoint_state", "pbt_trial", "perturbation_events",
    "pick_best", "plot_pbt", "policy_fingerprint", "prepare", "read_history", "run_tune",
    "save_run_checkpoint", "sb3_value", "search_config", "search_space", "trial_run_config",
    "trial_timelines",
]
