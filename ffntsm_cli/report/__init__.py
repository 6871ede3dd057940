"""Writing results: CSV tables, PNG figures and the run manifest."""
