"""The paper's experiments (Sec. 9.1–9.5) as studies: the design task, then its evaluation.

A study runs an experiment's task file (``examples/paper/NAME.yaml``) through the job
machinery, embedded (:class:`services.paper.runner.EmbeddedStudy`: a SQLite store in the
study's folder, the coordinator, the inline executor) or on a pool (the CLI's API client), and
then applies the paper's evaluation protocol: the start shape, every natural base and the
optimised shape are each flown again under the same K fresh launches α (default 12) drawn from
the task's p(α) with a seed of their own, never the optimiser's. The best natural base is the
base with the lowest mean loss over those flights; the report gives the mean and spread of each
design, the relative change of the optimised design against the best base, and the figures
(loss curve, radar of the weights as the paper's Figs. 10–11, the shapes before and after,
trajectories).

Everything a study has done is in its store: started again after a kill, it continues the
task where the store has it and flies only the re-flights that have no result yet.

The modules, by concern (each imports only those listed before it):

- ``experiments``: the experiments and the columns they run in, and their task specs;
- ``evaluation``: the evaluation protocol: the designs, their fresh α and job payloads, the
  losses over the re-flights and the evaluation's report;
- ``report``: the evaluation as a plain-text table;
- ``runner``: running a study: the backends (embedded, or a pool), the folder's lock, the
  design task, the evaluation and the validation at a finer lattice;
- ``robustness``: Sec. 9.3's comparison, the same task optimised with its p(α) and at the
  nominal launch alone, both designs judged under the same fresh α;
- ``figures``: the study's PNGs.
"""
