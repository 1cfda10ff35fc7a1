"""E-TraMamba and its parts: selective scan, Mamba block, tokens, refinement, heads, loss (torch only)."""
