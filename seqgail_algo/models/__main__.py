"""``python -m seqgail_algo.models``: the shipped models' table of docs/saving.md."""

from seqgail_algo.models import markdown

print(markdown())
