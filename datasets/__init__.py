"""dray.datasets: synthetic port routes, weather, designed experiments into Parquet.

Built in a later issue (see the project's issue list); depends on dray.physics only.
"""
