"""The results page (``docs/results.md``) as a package: from the per-run records that
``scripts/results_runs.py`` writes to the page's tables.

One job per module, each layer reading only those before it:

- :mod:`~itdt_rl.reporting.constants`: the algorithms, the paper's numbers, the settings;
- :mod:`~itdt_rl.reporting.statistics`: means, CIs, percentages, tests and verdicts;
- :mod:`~itdt_rl.reporting.records`: loading the records and reading what each was run under;
- :mod:`~itdt_rl.reporting.formatting`: how numbers, points and columns are written;
- :mod:`~itdt_rl.reporting.aggregates`: every figure's statistics from its records;
- :mod:`~itdt_rl.reporting.tables`: the per-figure tables;
- :mod:`~itdt_rl.reporting.claims`: the summary, one row per claim of the paper;
- :mod:`~itdt_rl.reporting.coordination`, :mod:`~itdt_rl.reporting.on_policy` (with
  :mod:`~itdt_rl.reporting.on_policy_diagnostics` and :mod:`~itdt_rl.reporting.on_policy_figures`): the campaigns beyond the paper;
- :mod:`~itdt_rl.reporting.page`: the page's blocks, their filling and the command line
  (``python scripts/results_page.py [--check]``).

The records themselves are written by a campaign's jobs (``scripts/results_runs.py``):

- :mod:`~itdt_rl.reporting.learner`: the library that trains and scores (a tree, or a
  worktree of one commit), run in subprocesses;
- :mod:`~itdt_rl.reporting.record_fields`: what a run's and a reference's record hold;
- :mod:`~itdt_rl.reporting.campaign`: the jobs (train, score and export a run; score a
  reference; score a policy zero-shot) and the checks of the command line.

The statistics (every mean over training seeds unless said otherwise):

- utility per slot: mean and 95% CI (Student t over seeds); the optimality score
  ``(J - J_random) / (J_optimum - J_random)`` of the mean; fidelity and delay likewise;
- the paper's percentages (SU-HATD3 over X by p%): ``100 (m_A - m_B) / |m_B|`` on the
  utility above random's, ``J - J_random`` (positive for any policy better than random,
  so a ratio of it means something even where returns are negative), and on the utility
  itself where both means are positive; a seeded percentile bootstrap over the seeds
  (each algorithm's seeds resampled on their own,
  :data:`~itdt_rl.reporting.constants.BOOTSTRAP` resamples) gives the 95% CI; Welch's t
  test (two-sided) compares the seeds;
- convergence, from each run's evaluation curve (the 16 scoring episodes every 10
  iterations): the first evaluation at or above greedy's utility, and the first at or
  above 95% of the run's final level measured from random's,
  ``J_random + 0.95 (J_final - J_random)``, in frames and in training minutes; a run that
  never reaches a level is counted and left out of that mean;
- the verdict of a comparison (:func:`~itdt_rl.reporting.statistics.verdict`): with fewer
  than 2 seeds on either side "n too small"; else "reproduced" if the difference is in
  the paper's direction with Welch p < 0.05, "refuted" if it is against it with
  p < 0.05, and "not significant at n=a/b" otherwise.
"""
