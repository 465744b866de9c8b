"""BT.CPP 4.10's own gtest suite as data: case files (`cases/*.toml`), their test nodes
(`nodes.py`) and the harness that loads and ticks them (`harness.py`), collected by
tests/test_btcpp_gtests.py."""
