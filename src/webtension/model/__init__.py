"""Line parameters and the paper's linear models (active, passive, simplified passive)."""
