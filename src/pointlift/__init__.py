"""pointlift: sparse point-cloud humans made photoreal, in real time, in VR."""

__version__ = "0.1.0"
