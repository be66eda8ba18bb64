"""bench/gpu_check.py keeps working: the same script at a size a CPU runs in seconds."""
import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_gpu_check_runs_on_cpu_at_tiny_size(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("gpu_check", ROOT / "bench" / "gpu_check.py")
    gpu_check = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gpu_check)
    code = gpu_check.main(["--out", str(tmp_path), "--preset", "tiny", "--size", "64x96", "--steps", "6",
                           "--batch-size", "1", "--device", "cpu"])
    report = json.loads(capsys.readouterr().out)
    assert report["device"] == "cpu" and report["steps"] == 6 and report["input"] == "64x96"
    assert report["losses_finite"] and report["train_images_per_second"] > 0 and report["peak_memory_mb"] > 0
    assert code == (0 if report["losses_falling"] else 1)
