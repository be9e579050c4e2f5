"""Command-line tools. Each module here that defines ``register(subparsers)`` adds one
``vinkit <command>``; heavy imports stay inside the handlers so ``vinkit --help`` is fast."""
