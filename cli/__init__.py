"""fosc command-line interface (installed as fosc.cli; `fosc` console script = fosc.cli.app:main)."""
