"""Numbers in README.md and docs/*.md generated from committed artifacts: `make docs` writes
them, tests/test_docs_numbers.py fails where one differs from what its artifact gives."""
