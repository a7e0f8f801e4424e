"""``python -m cli``: the ``samara`` command line without its console script."""

from cli import main

main()
