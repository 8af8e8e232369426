"""sim stage of the pipeline (paper Fig. 1)."""
