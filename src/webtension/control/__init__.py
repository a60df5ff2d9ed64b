"""Controllers: the paper's PI, IMC and STC, industrial dancer control, and beyond."""
