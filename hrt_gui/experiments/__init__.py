"""Experiments on the virtual machines: the paper's Table 1, the comparison beyond it, the family.

This package sits above the library it exercises: it may import :mod:`hrt_gui.machine`,
:mod:`hrt_gui.identification` and :mod:`hrt_gui.learning`; nothing in the library imports
it (``tests/test_architecture.py``).

* :mod:`.identified`: the model identified from the virtual machine's simulated records.
* :mod:`.paper_table1`: the paper's Table 1 values.
* :mod:`.table1`: Table 1 reproduced on the virtual machine.
* :mod:`.beyond`: the model-based method beside linear c₁ = 1, with and without scatter.
* :mod:`.plots`: Figure 6-like pictures of a Table 1 run.
* :mod:`.family_bench`: the default method and linear c₁ = 1 on every shipped machine
  (``hrt bench machines``); :mod:`.family_tables`: its tables, summary and goals.
"""
