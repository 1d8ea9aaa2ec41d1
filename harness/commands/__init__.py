"""The ``harness`` commands, one module each (``harness/cli.py`` names them): every module has
``add_arguments(parser)`` and ``main(args)``, and imports what its command needs when it runs."""
