"""Reports: the reproduction report of ``vopf reproduce`` (REPORT.md, reproduction.json)."""
