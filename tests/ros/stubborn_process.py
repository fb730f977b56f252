"""A process that ignores SIGINT and starts a grandchild, to test the launcher's escalation.

Prints ``grandchild <pid>`` and then ``stubborn ready``. With ``--ignore-term`` it ignores SIGTERM too.
"""

import signal
import subprocess
import sys
import time

signal.signal(signal.SIGINT, signal.SIG_IGN)
if '--ignore-term' in sys.argv:
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
child = subprocess.Popen(['sleep', '120'])
print(f'grandchild {child.pid}', flush=True)
print('stubborn ready', flush=True)
while True:
    time.sleep(0.2)
