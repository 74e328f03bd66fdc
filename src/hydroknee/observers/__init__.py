"""State observers: the high-gain velocity observer of section 3.2."""
