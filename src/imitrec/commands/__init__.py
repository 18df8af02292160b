"""Command modules of the ``imitrec`` command line; each registers on ``imitrec.cli.app``."""
