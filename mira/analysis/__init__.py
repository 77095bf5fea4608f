"""Analysis of campaign records: seed aggregation, pairing, bootstrap CIs and paired tests."""
