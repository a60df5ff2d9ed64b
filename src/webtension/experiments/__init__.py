"""The paper's experiments re-run in simulation (``webtension reproduce``)."""
