"""crirl: Python client of the crirl CR-IRL service.

    from crirl import Client, formats
    with Client("localhost:50051") as c:
        ds = c.upload(formats.read("expert.h5"))          # Minari/D4RL, npz, JSONL, CSV
        job = c.submit(ds.dataset_id, eps=0.1)
        c.watch(job.job_id, callback=lambda e: print(e.phase, e.progress))
        table = c.result(job.job_id).reward_table         # numpy (num_states x num_actions)
"""
from crirl import formats
from crirl.client import FINISHED, Client, Result, state_name
from crirl.formats import Dataset, FormatError, read

__version__ = "0.1.0"
__all__ = ["Client", "Dataset", "FormatError", "FINISHED", "Result", "formats", "read", "state_name"]
