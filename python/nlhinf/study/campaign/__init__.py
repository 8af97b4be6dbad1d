"""Robustness campaigns: Monte Carlo over uncertain parameters on Dask, worst-case search,
results as Parquet chunks that a killed campaign resumes from.

See ``docs/campaign.md``; the pieces, one concept per module:

- :mod:`.uncertainty`: :class:`Uncertain` declarations, knobs, per-run seeds;
- :mod:`.disturbances`: the disturbance classes (constant, step, sinusoid, band-limited noise);
- :mod:`.controllers`: the controller types a campaign can evaluate (:func:`register_controller`);
- :mod:`.spec`: :class:`Campaign`, its TOML file (:func:`load_campaign`) and :func:`run_campaign`;
- :mod:`.rules`: the checks that need no design; :mod:`.planning`: from a campaign to its plan;
- :mod:`.plan`: :class:`CampaignPlan`, what every stage after the checks shares;
- :mod:`.metrics`: the metrics of one run; :mod:`.engine`: one chunk of runs (a Dask task);
- :mod:`.store`: the output folder (manifest, Parquet chunks, resume);
- :mod:`.runner`: the Dask cluster and the campaign loop; :mod:`.progress`: the terminal line;

Imports go one way, in this order from the bottom: uncertainty, disturbances, controllers,
metrics, progress; plan; engine; store, summary; worst_case; runner; rules, planning, spec
(:func:`run_campaign` loads the runner when it runs).
- :mod:`.summary`: failure probability, quantiles, worst runs, figures;
- :mod:`.worst_case`: the worst-case search (differential evolution).
"""

from .controllers import CONTROLLERS, ControllerKind, register_controller
from .disturbances import ConstantDisturbance, NoiseDisturbance, SinusoidDisturbance, StepDisturbance
from .plan import CampaignPlan, WorstCaseOptions
from .spec import Campaign, campaign_from_dict, load_campaign, run_campaign
from .uncertainty import CampaignError, Knob, Uncertain, run_seed

__all__ = [
    "Campaign",
    "CampaignPlan",
    "WorstCaseOptions",
    "campaign_from_dict",
    "load_campaign",
    "Uncertain",
    "Knob",
    "run_seed",
    "CampaignError",
    "ConstantDisturbance",
    "StepDisturbance",
    "SinusoidDisturbance",
    "NoiseDisturbance",
    "CONTROLLERS",
    "ControllerKind",
    "register_controller",
    "run_campaign",
    "CampaignResult",
    "worst_case_search",
    "clopper_pearson",
]


def __getattr__(name):  # the parts that need dask, pyarrow or matplotlib load when first used
    if name == "CampaignResult":
        from .runner import CampaignResult

        return CampaignResult
    if name == "worst_case_search":
        from .worst_case import worst_case_search

        return worst_case_search
    if name == "clopper_pearson":
        from .summary import clopper_pearson

        return clopper_pearson
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
