"""Sub-commands of the ``nicosim`` command line.

Each module here defines ``register(subparsers)``, which adds its sub-command(s) with
``set_defaults(func=...)``; ``func(args)`` returns the exit code. The CLI discovers the modules
itself, so a new command is a new file here and nothing else.
"""
