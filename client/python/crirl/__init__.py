"""crirl: Python client of the crirl CR-IRL service, and its rewards offline.

    from crirl import Client, RewardModel, formats
    with Client("localhost:50051") as c:
        data = formats.read("taxi/trajectories.csv", num_states=501, num_actions=6)
        result = c.run(data, features="taxi/features.csv", absorbing_state=500, eps=0.1)
    model = result.reward_model()                        # local, no server needed
    r = model(states, actions)                           # numpy batches
    model = RewardModel.load("model.json")               # crirl solve --model / --out files

crirl.errors maps gRPC codes to exceptions (NotFound is a LookupError,
InvalidArgument a ValueError, ...); crirl.wrappers puts a learned reward
into a gymnasium-style environment.
"""
from crirl import errors, formats
from crirl.client import Client
from crirl.messages import FINISHED, JOB_STATES, DatasetInfo, Job, JobEvent, Result, state_name
from crirl.errors import JobFailed
from crirl.formats import Dataset, FormatError, read
from crirl.reward_model import KnnOptions, KnnRewardModel, RewardModel, TableRewardModel

__version__ = "0.1.0"
__all__ = ["Client", "Dataset", "DatasetInfo", "FINISHED", "FormatError", "JOB_STATES", "Job",
           "JobEvent", "JobFailed", "KnnOptions", "KnnRewardModel", "Result", "RewardModel",
           "TableRewardModel", "errors", "formats", "read", "state_name"]
