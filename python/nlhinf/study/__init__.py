"""The studies: scenarios, the paper's reproduction, its report and plots."""
