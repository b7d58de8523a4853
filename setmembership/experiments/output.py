"""What every command's job shares: its output directory, its executor, its trial loop.

* :class:`OutputDirectory` -- a command's files are written into a temporary
  directory next to the target and moved into place at the end, so that a
  folder never mixes two runs, and an interrupted run leaves the previous one
  as it was (or says exactly what is left);
* :class:`SerialExecutor` -- a :class:`concurrent.futures.Executor` that runs
  in the calling process (for tests, debugging and profiling);
* :func:`run_trials` -- run independent trials on any executor, stopping an
  executor of our own at once on an error or Ctrl-C.
"""

import os
import shutil
import tempfile
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed

__all__ = ["OutputDirError", "InterruptedAfterCommit", "OutputDirectory", "SerialExecutor", "ignore_sigint", "run_trials"]


class OutputDirError(ValueError):
    """An output directory that cannot be written or must not be replaced."""


class InterruptedAfterCommit(KeyboardInterrupt):
    """Ctrl-C arrived after the new output directory was moved into place, while the old one was deleted.

    Parameters
    ----------
    path : str
        The output directory (it holds the new run, complete).
    leftover : str or None
        What is left of the previous run (a hidden directory next to ``path``),
        if the delete could not be finished.
    """

    def __init__(self, path, leftover=None):
        super().__init__(path)
        self.path = path
        self.leftover = leftover


class OutputDirectory:
    """Write a command's files into a temporary directory next to ``path``; move it into place at the end.

    Use as a context manager: ``with OutputDirectory(path, names) as tmp:``
    write the files into ``tmp``. On a normal exit the temporary directory
    *replaces* ``path`` as a whole, so ``path`` then holds exactly the files of
    this run (never a mix with an earlier run); an existing ``path`` is renamed
    aside first and removed only once the new directory is in place. On any
    exception (including ``KeyboardInterrupt``) the temporary directory is
    removed and ``path`` is left as it was.

    Because the old directory is deleted, an existing ``path`` must be a
    directory that holds only files this command writes (``owned``): a
    mistyped ``--out`` never deletes anything else. Missing parent directories
    are created (as ``mkdir -p`` does).

    Parameters
    ----------
    path : str or path
        The output directory.
    owned : iterable of str
        File names the command writes.

    Attributes
    ----------
    replaced : bool
        After a successful exit: whether an earlier directory was replaced.
    """

    def __init__(self, path, owned):
        # resolved: a symbolic link to a results directory replaces the directory, not the link
        self.path = os.path.realpath(os.path.abspath(os.fspath(path)))
        self.owned = frozenset(owned)
        self.tmp = None
        self.replaced = False

    def check(self):
        """Raise :class:`OutputDirError` if ``path`` cannot be written or must not be replaced.

        Writability is probed by creating and removing an empty temporary
        directory in the nearest existing ancestor of ``path``; nothing else
        is touched.

        Returns
        -------
        bool
            Whether ``path`` exists (and would be replaced).
        """
        path = self.path
        cwd = os.path.realpath(os.getcwd())
        if cwd == path or cwd.startswith(path.rstrip(os.sep) + os.sep):
            raise OutputDirError(f"{path} is (or contains) the current directory; choose another output directory")
        if os.path.lexists(path):
            if not os.path.isdir(path):
                raise OutputDirError(f"{path} exists and is not a directory")
            foreign = sorted(n for n in os.listdir(path) if n not in self.owned)
            if foreign:
                shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
                raise OutputDirError(f"{path} holds files this command does not write ({shown}); it would be "
                                     "replaced as a whole, so choose a new or empty directory")
        anc = os.path.dirname(path)
        while not os.path.lexists(anc):  # nearest existing ancestor: where the parents would be created
            anc = os.path.dirname(anc)
        if not os.path.isdir(anc):
            raise OutputDirError(f"cannot create {path}: {anc} is not a directory")
        try:  # a real probe: permissions alone say nothing for root, read-only file systems, /proc
            os.rmdir(tempfile.mkdtemp(prefix=".setmembership-probe-", dir=anc))
        except OSError as exc:
            raise OutputDirError(f"cannot create {path}: {anc} does not accept new directories "
                                 f"({exc.strerror or exc})") from None
        return os.path.isdir(path)

    def __enter__(self):
        self.check()
        parent = os.path.dirname(self.path)
        try:
            os.makedirs(parent, exist_ok=True)
            self.tmp = tempfile.mkdtemp(prefix=f".{os.path.basename(self.path)}.partial-", dir=parent)
        except OSError as exc:
            raise OutputDirError(f"cannot write in {parent}: {exc.strerror or exc}") from exc
        # mkdtemp makes a private (0700) directory; the results get the usual permissions
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o777 & ~umask)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return False
        try:
            self._commit()
        except InterruptedAfterCommit:
            raise
        except BaseException:
            shutil.rmtree(self.tmp, ignore_errors=True)
            raise
        return False

    def _commit(self):
        old = None
        if os.path.lexists(self.path):
            self.check()  # the directory may have changed while we computed
            old = tempfile.mkdtemp(prefix=f".{os.path.basename(self.path)}.old-", dir=os.path.dirname(self.path))
            os.rmdir(old)  # only the unique name is wanted
            os.rename(self.path, old)
        try:
            os.rename(self.tmp, self.path)
        except BaseException:
            if old is not None:
                os.rename(old, self.path)
            raise
        self.replaced = old is not None
        if old is not None:
            try:
                shutil.rmtree(old, ignore_errors=True)
            except KeyboardInterrupt:  # the new run is already in place: finish the delete, then say so
                shutil.rmtree(old, ignore_errors=True)
                raise InterruptedAfterCommit(self.path, old if os.path.lexists(old) else None) from None


class SerialExecutor(Executor):
    """A :class:`concurrent.futures.Executor` that runs each task at once in the calling process."""

    def submit(self, fn, /, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` now; return a completed :class:`~concurrent.futures.Future`."""
        fut = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # delivered through the future, as a pool would
            fut.set_exception(exc)
        return fut


def ignore_sigint():
    """Worker start: leave Ctrl-C to the parent (otherwise every worker prints a traceback)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_trials(executor, workers, results, progress, submit):
    """Run trial ``i`` as ``submit(executor, i)`` (a future) for every slot of ``results``, in place.

    Without an ``executor`` a process pool of our own is made (``workers``
    processes, Ctrl-C left to this process) and shut down at the end; on an
    error or Ctrl-C it stops at once: the trials not started are cancelled and
    its running workers ended. An executor the caller gave is left running.

    Parameters
    ----------
    executor : concurrent.futures.Executor or None
        Where the trials go; None: a :class:`~concurrent.futures.ProcessPoolExecutor` of our own.
    workers : int or None
        Processes of our own pool (None: as many as CPUs).
    results : list
        One slot per trial, filled in place with each trial's result.
    progress : callable or None
        ``progress(done, total, label)`` after each finished trial.
    submit : callable
        ``submit(executor, i)`` submits trial ``i`` and returns its future.
    """
    own = executor is None
    if own:
        executor = ProcessPoolExecutor(max_workers=workers, initializer=ignore_sigint)
    trials = len(results)
    try:
        futs = {submit(executor, i): i for i in range(trials)}
        for n_done, fut in enumerate(as_completed(futs), 1):
            results[futs[fut]] = fut.result()
            if progress is not None:
                progress(n_done, trials, f"trial {futs[fut]}")
    except BaseException:
        if own:
            procs = list((getattr(executor, "_processes", None) or {}).values())  # shutdown() forgets them
            executor.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                proc.terminate()
        raise
    if own:
        executor.shutdown()
