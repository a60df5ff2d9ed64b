"""The interactive dancer designer served on 127.0.0.1 (``webtension app``)."""
