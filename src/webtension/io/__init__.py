"""Input and output of measured data: DAQ tension logs (:mod:`webtension.io.logs`)."""
