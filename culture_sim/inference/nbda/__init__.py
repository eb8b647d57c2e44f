"""Network-based diffusion analysis (NBDA): is a behaviour spreading along the network?

The additive model of Franz & Nunn (2009) and Hoppitt, Boogert & Laland (2010): an
individual ``i`` that does not yet know the behaviour acquires it at the rate

    lambda0 * (1 + s * sum_j a_ji z_j(t))

where ``a_ji`` is the weight of the edge ``j -> i`` (``i`` observes ``j``), ``z_j(t)`` is 1
once ``j`` has acquired it, ``lambda0`` is the asocial (baseline) rate and ``s`` the social
transmission rate: each unit of connection to a knowledgeable individual adds ``s`` times the
baseline rate. ``s = 0`` is the asocial model.

Two models are fitted by maximum likelihood (``scipy.optimize``), each against its asocial
model by AICc:

- **OADA** (order of acquisition): the likelihood of who acquired next, given who could;
  ``lambda0`` cancels. Individuals recorded at the same time (or the same order) are a tied
  group: each was at risk with the network as it was before any of them acquired (none of
  them learns from another), and the group's probability, the sum over its orders, is
  ``d!`` times Efron's approximation of the mean over them (OADA is a proportional-hazards
  partial likelihood, and Efron's is the standard treatment of tied times there; it is
  exact when the tied have the same rate);
- **TADA** (time of acquisition, constant ``lambda0``), in discrete time: the observation is
  cut at every recorded time (and, in a results folder, at every exposure); during an
  interval ``(t_{k-1}, t_k]`` the rate stays as the network was at ``t_{k-1}``, so an
  individual recorded at ``t_k`` acquired in that interval with probability
  ``1 - exp(-rate * (t_k - t_{k-1}))``, and one still naive survived it with
  ``exp(-rate * (t_k - t_{k-1}))``. This is the exact likelihood of data recorded at discrete
  times (daily observations; the exposures of a culture_sim run) and handles ties the same
  way; individuals never seen to acquire are censored at the end of the observation.

The 95 % interval of ``s`` is the profile-likelihood one: every ``s >= 0`` whose profile
log-likelihood (maximised over ``lambda0`` for TADA) is within ``chi2_1(0.95) / 2`` of the
maximum; ``s = inf`` means no asocial acquisition is detectable (the baseline goes to 0 and
every acquisition is explained by connections). Several diffusions (the runs of a results
folder, several groups of animals) are pooled: one ``s`` and one ``lambda0`` for all, their
log-likelihoods summed.

Typical use::

    from culture_sim.inference.nbda import fit, folder_diffusions, read_user_data
    data = read_user_data("acquisitions.csv", "edges.txt")   # or folder_diffusions("reports/x")
    for group, diffusions in data.groups.items():
        for f in fit(diffusions):
            print(group, f.model, f.s, f.s_low, f.s_high)
"""

from .data import Dataset, folder_diffusions, read_network, read_user_data
from .model import (
    COLUMNS,
    DROP_95,
    Diffusion,
    Events,
    Fit,
    aicc,
    events,
    fit,
    oada_loglik,
    simulate,
    tada_loglik,
)
from .output import FIGURE, profile_figure, run_nbda, write_results

__all__ = [
    "Diffusion",
    "Events",
    "Fit",
    "COLUMNS",
    "events",
    "oada_loglik",
    "tada_loglik",
    "fit",
    "aicc",
    "read_network",
    "read_user_data",
    "folder_diffusions",
    "write_results",
    "run_nbda",
    "simulate",
    "profile_figure",
    "Dataset",
    "FIGURE",
    "DROP_95",
]
