"""maps layer of dmgrasp."""
