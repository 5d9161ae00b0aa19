"""Neural enhancement: architectures (``arch``), losses (``losses``) and metrics (``metrics``).

Design note: ``paper`` is the reference implementation of Table 1; ``fast`` is the
deployed design and is held against ``paper`` in bench/nn_latency.py (speed) and
bench/ablation.py / ``pointlift eval`` (quality). Both export to ONNX through
``pointlift.export`` and are run by onnxruntime for every number we report.
"""
