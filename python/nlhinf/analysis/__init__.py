"""Analysis of closed-loop results: step-response metrics and the L2-gain check."""
