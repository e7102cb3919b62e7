"""search layer of dmgrasp."""
