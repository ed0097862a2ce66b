"""Networks of guideways: links joined at diverges, merges and joins, off-line stations
(docs/network.md)."""
