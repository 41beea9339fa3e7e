"""dray.datasets: synthetic port routes, climatology weather, designed experiments into Parquet.

    from dray.datasets.design import load_spec
    from dray.datasets.build import build_dataset, read_dataset

Depends on dray.physics only.
"""
