"""Reports that re-run published experiments on this implementation (``dpp paper``)."""
