"""dray.cli: the command line (``dray ...``); see dray.cli.main."""
