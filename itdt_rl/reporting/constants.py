"""The results page's fixed inputs: the algorithms and their labels, the paper's numbers,
the statistics' settings, the records' setting markers, and the page's blocks."""
from __future__ import annotations

#: The setting marker of a record whose policy is a Fig. 4a policy scored at another
#: scale without training (written by ``scripts/results_runs.py``).
ZERO_SHOT = "zero_shot_from=fig4a"
#: The setting marker of a record trained from a Fig. 4a policy at another scale.
WARM_START = "warm_start_from=fig4a"

ALGOS = ("su_hatd3", "haddpg", "matd3", "maddpg", "hasac", "masac")


LABELS = {"su_hatd3": "SU-HATD3", "haddpg": "HADDPG", "matd3": "MATD3", "maddpg": "MADDPG",
          "hasac": "HASAC", "masac": "MASAC", "mappo": "MAPPO", "happo": "HAPPO",
          "ippo": "IPPO"}


#: The paper's Fig. 4a: SU-HATD3's advantage over each baseline, in percent.
PAPER_PERCENT = {"maddpg": 39.0, "matd3": 12.56, "haddpg": 11.8}


REFERENCES = ("random", "greedy", "optimum")


BOOTSTRAP = 10_000


ALPHA = 0.05


SEED = 0


#: The end of a run whose evaluations :func:`end_stability` reads: its last 40% of frames
#: (iterations 150-250 of the headline's 250).
END_WINDOW = 0.4


#: The pairs that differ in the update order alone (sequential, simultaneous), for the
#: paper's claim that the sequential update learns more stably (Sec. I and V-A).
ORDER_PAIRS = (("su_hatd3", "matd3"), ("haddpg", "maddpg"))


ONE_POLICY = " (one policy each: over its 16 episodes, not over seeds)"


#: The settings whose policies come from a Fig. 4a run (at N=5, R=40: that run itself).
FROM_FIG4A = (ZERO_SHOT, WARM_START)


#: How a setting reads in a column's label.
SETTING_LABELS = {ZERO_SHOT: "zero-shot from N=5, R=40",
                  WARM_START: "warm-started from N=5, R=40"}


#: What a figure costs, by the records' wall clock (two runs at once, one core each; it
#: varies with the machine): runs of 800k frames took 13-90 minutes, warm starts of 96k
#: frames from Fig. 4a's policies 2.0-7.9 minutes of training.
WARM_COST = "warm-started runs of 96k frames, 2-8 core-minutes each"


COST = {
    "fig4a": "20 runs of 800k frames, 13-90 core-minutes each",
    "fig4b": "3 rates x 3 seeds = 9 runs of 800k frames, 13-90 core-minutes each",
    "fig4c": f"4 points x (2 algorithms x 3 seeds + 3 per_task) = 36 {WARM_COST}, after "
             "Fig. 4a's 3 per_task runs",
    "fig6a": f"3 new points x 9 = 27 {WARM_COST}, after Fig. 4a's 3 per_task runs",
    "fig6b": f"3 new points x 9 = 27 {WARM_COST}, after Fig. 4a's 3 per_task runs",
    "fig6c": f"4 points x 9 = 36 {WARM_COST}, after Fig. 4a's 3 per_task runs",
    "fig6c_ranking": "3 seeds each of SU-HATD3, MADDPG, MATD3 and HADDPG warm-started at "
                     f"f=2000: 6 {WARM_COST} beside the figure's own",
    "fig10": "a fig4a SU-HATD3 policy file, then ~5 core-minutes",
}


PAPER_TRENDS = {"fig6a": "utility rises with N", "fig6b": "utility rises with R",
                "fig6c": "utility rises with f"}


#: The on-policy campaigns' record folders under docs/results/, each with its own tables
#: and figure: the first (the UAVs' KL stop, fb2d745), the second (adaptive rates, the
#: sensors at 2e-3, cd24dd9), the third (the same with the UAVs' split credit, 4e9cc96),
#: the fourth (mappo.yaml's setting at dbcd78b: the UAVs' weights on their slot's share,
#: their flight held; the setting's earlier forms were stopped: docs/algorithms.md), the
#: fifth (d43ebb7: the sensors' difference credit, beside SU-HATD3 and IPPO).
ON_POLICY_CAMPAIGNS = ("on_policy_kl_stop", "on_policy", "on_policy_split", "on_policy_slot",
                       "on_policy_difference")


#: The page's image blocks and the files they show, under docs/results/.
FIGURE_FILES = {
    "fig4a_figure": ["fig4a/fig4a.png"], "fig5_figure": ["fig4a/fig5.png"],
    "fig4b_figure": ["fig4b/fig4b.png"],
    **{f"{n}_figure": [f"{n}/{n}_makespan.png", f"{n}/{n}_per_task.png"]
       for n in ("fig6a", "fig6b", "fig6c")},
    "fig10_figure": [f"fig10/{p}.png" for p in ("trained", "greedy", "optimum")],
    "coordination_figure": ["coordination/coordination.png"],
    **{f"{n}_figure": [f"{n}/{n}.png"] for n in ON_POLICY_CAMPAIGNS},
    "on_policy_batch_figure": ["on_policy_batch/on_policy_batch.png"],
}


#: The page's table blocks.
TABLE_BLOCKS = ("answer", "headline", "fig4a", "fig4a_percent", "fig4a_convergence",
                "fig4a_stability", "fig5", "fig4b", "fig4c", "fig6a", "fig6b", "fig6c",
                "coordination", "on_policy_batch",
                *(f"{n}{part}" for n in ON_POLICY_CAMPAIGNS
                  for part in ("", "_verdicts", "_diagnostics")))


#: The records' folder of a table block whose name is not its figure's (the others: their
#: figure's if they start with it, else Fig. 4a's).
BLOCK_FOLDERS = {f"{n}{part}": n for n in ON_POLICY_CAMPAIGNS
                 for part in ("_verdicts", "_diagnostics")}


#: The on-policy learners.
ON_POLICY_ALGOS = ("mappo", "happo", "ippo")


#: The learners of the on-policy campaign, in the table's order.
ON_POLICY_CAMPAIGN = (*ON_POLICY_ALGOS, "su_hatd3")


#: The batch setting of an on-policy record that does not set it (the library's defaults:
#: ``train.num_envs`` and the on-policy updater's ``steps``, ``epochs``, ``minibatches``).
ON_POLICY_DEFAULTS = {"train.num_envs": 64, "algo.updater.steps": 50, "algo.updater.epochs": 5,
                      "algo.updater.minibatches": 2}


#: The overrides that bound a run or its bookkeeping, not what it learns.
BOOKKEEPING_KEYS = ("train.max_minutes=", "train.total_frames=", "train.eval_every=")


#: The on-policy campaign's claims: (a, b, claim), each tested as "a is higher than b".
ON_POLICY_CLAIMS = (("happo", "mappo", "the sequential update helps on-policy too"),
                    *((a, "su_hatd3", "higher than SU-HATD3") for a in ON_POLICY_ALGOS))


SUMMARY_HEADER = ["claim", "paper", "ours (95% CI)", "learner",
                  "budget: frames / updates / minutes per run", "seeds", "episodes", "verdict"]


#: The structured defaults' three rates (UAV actors, sensor actors, critics): Fig. 4b's context row.
DEFAULT_RATES = ("1e-4", "3e-4", "1e-3")


#: The paper's Fig. 6c at f=2000: SU-HATD3's advantage over each baseline, in percent.
PAPER_PERCENT_F2000 = {"maddpg": 150.0, "matd3": 33.0, "haddpg": 8.0}


RANKING_POINT = ("env.uav_frequency=[2000,2000]",)


#: The scale figures whose text claims SU-HATD3 above every baseline at every point.
OUTPERFORMS = {"fig6a": "N", "fig6b": "R"}


SYMBOLS = {"num_uavs": "N", "num_sensors": "R", "uav_frequency": "f"}


#: The grid point of Fig. 6a and 6b that is Fig. 4a's (N=5, R=40).
SHARED_POINT = {"fig6a": "env.num_uavs=5", "fig6b": "env.num_sensors=40"}
