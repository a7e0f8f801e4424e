"""The benchmarks behind ``samara bench …``, one module each; the CLI parses and prints.

- :mod:`services.bench.optimizer`: the optimisers on a synthetic objective (``optimizer``);
- :mod:`services.bench.quality`: the exact self-intersection count (``quality``);
- :mod:`services.bench.lbm`: the coupled flight step on the lattice (``lbm``);
- :mod:`services.bench.shoot`: Exp* on the natural templates (``shoot``);
- :mod:`services.bench.service`: the coordinator and queue, and the worker pool, with real
  Redis and ``samara worker`` processes (``queue``, ``pool``).
"""
