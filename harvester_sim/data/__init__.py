"""Package data: the single transcription of the paper's printed values (paper_values.json)."""
