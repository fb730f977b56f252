"""Record the shipped checkpoint's outputs on the fixed input of test_adci_wiring.py.

Run it when the shipped checkpoint changes, with the code that the new checkpoint was trained with:

    .venv/bin/python tests/model/record_shipped_outputs.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch
from safetensors.torch import save_file

sys.path.insert(0, str(Path(__file__).parent))
from test_adci_wiring import REFERENCE, SHIPPED, _shipped_outputs

from geolang_core.model import load_checkpoint
from geolang_core.model.file_hash import file_sha256


def main() -> int:
    model = load_checkpoint(SHIPPED).eval()
    outputs = _shipped_outputs(model)
    metadata = {
        'checkpoint_sha256': file_sha256(SHIPPED.with_suffix('.safetensors')),
        'torch': torch.__version__,
        'cpu_capability': torch.backends.cpu.get_cpu_capability(),
        'adci_inputs': str(model.config.adci.inputs),
    }
    save_file({k: v.contiguous() for k, v in outputs.items()}, str(REFERENCE), metadata=metadata)
    print(f'wrote {REFERENCE} ({", ".join(sorted(outputs))})')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
