"""The applications: the ``biped`` command line and what its subcommands run. Nothing imports this package."""
