"""Export of webtension's controllers to the tools that run a real line.

:mod:`webtension.export.plc` writes IEC 61131-3 Structured Text function blocks and a PLCopen
XML (TC6 v2.01) project, and executes the Structured Text it writes to check it against the
controller kernels.
"""
