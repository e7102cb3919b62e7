"""dynamics layer of dmgrasp."""
