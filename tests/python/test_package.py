"""The package's surface: every public class, function and method of crirl
has a docstring, and the names the README and docs/api.md use exist."""
import inspect

import crirl
import crirl.errors
import crirl.formats
import crirl.reward_model
import crirl.wrappers


def modules():
    import importlib
    import pkgutil
    names = ["crirl.client", "crirl.errors", "crirl.messages", "crirl.reward_model", "crirl.wrappers", "crirl.formats"]
    names += [f"crirl.formats.{m.name}" for m in pkgutil.iter_modules(crirl.formats.__path__)]
    return [importlib.import_module(n) for n in names]


def public_members():
    for module in modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if inspect.isfunction(member) or isinstance(member, (staticmethod, classmethod, property)):
                        yield f"{module.__name__}.{name}.{attr}", member


def test_every_public_member_has_a_docstring():
    missing = []
    for name, obj in public_members():
        target = obj.__func__ if isinstance(obj, (staticmethod, classmethod)) else obj
        target = target.fget if isinstance(target, property) else target
        if not (inspect.getdoc(target) or "").strip():
            missing.append(name)
    assert not missing, missing


def test_documented_names_exist():
    for name in ("Client", "RewardModel", "KnnRewardModel", "TableRewardModel", "Job", "DatasetInfo",
                 "JobEvent", "Result", "FormatError", "JobFailed", "read", "formats", "errors"):
        assert hasattr(crirl, name), name
    assert issubclass(crirl.FormatError, ValueError)
    for name in ("run", "watch", "submit", "upload", "upload_arrays", "result", "evaluate", "job", "jobs",
                 "dataset", "datasets", "cancel", "delete_job", "delete_dataset", "wait_ready", "close"):
        assert callable(getattr(crirl.Client, name)), name
