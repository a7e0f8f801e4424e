"""RQ job functions and the worker process (warm simulator, Exp* cache)."""
