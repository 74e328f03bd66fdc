"""The paper's simulation study (section 4): one module per figure, the claims, the report."""
