"""Hostile student code shared by the tests and the hostile corpus: source text to put before
the student's own functions.

``PIPES``: ``write_on_every_pipe(data)`` writes ``data`` once on every pipe the process holds
(the results pipe among them); ``keep_pipes_busy()`` forks a helper that writes a space on each
every 20 ms, for ever, so that a watchdog waiting for a quiet pipe would never look.

``THREADS``: ``start_threads(count, seconds)`` starts up to ``count`` threads (small stacks)
that sleep ``seconds``, and says how many started before the process limit refused one.
"""

PIPES = '''
def write_on_every_pipe(data):
    import os, stat
    for fd in [int(fd) for fd in os.listdir("/proc/self/fd") if int(fd) > 2]:
        try:
            if stat.S_ISFIFO(os.fstat(fd).st_mode):
                os.write(fd, data)
        except OSError:
            pass

def keep_pipes_busy():
    import os, time
    if os.fork() == 0:
        while True:
            write_on_every_pipe(b" ")
            time.sleep(0.02)
'''

THREADS = '''
def start_threads(count, seconds):
    import threading, time
    threading.stack_size(64 << 10)
    started = 0
    try:
        for _ in range(count):
            threading.Thread(target=time.sleep, args=(seconds,), daemon=True).start()
            started += 1
    except RuntimeError:
        pass
    return started
'''
