"""Golden tests: today's exact outputs, pinned so that a refactoring can show it changed no number.

``cases.py`` defines every case, ``generate.py`` writes the goldens (``python -m tests.golden.generate``, a
deliberate step) and ``test_golden.py`` recomputes each case and compares it with ``==``.
"""
