"""Report: data -> matplotlib figures -> a self-contained HTML page."""
