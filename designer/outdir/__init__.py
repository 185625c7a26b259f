"""Write a ``--out DIR`` output folder without ever destroying a user's file.

Public rule of the command line (``docs/interfaces.md``): ``--out DIR`` never deletes or
overwrites a file that bottomfollow did not write, nor another command's results, nor the
command's own input. A folder that holds anything else is refused (exit 2) unless
``--force``, and a failure never leaves a half-written output folder behind.

bottomfollow leaves a manifest, :data:`MANIFEST`, in every folder it writes. It lists each
file written with its SHA-256 and the command that wrote it, so a later run can tell its
own, unmodified files from another command's results and from everything else.

The rules, for ``out`` written by ``command``:

* does not exist: the folder (and missing parents) is created by writing everything into
  a temporary sibling folder that is then renamed into place; its mode comes from the
  umask like any ``mkdir``. A place where no folder can be created (``/proc/x``, a
  read-only folder) is refused before any work.
* exists and is not a folder (a file, a symlink to a file, a dangling symlink, ...):
  refused, even with ``force``; a folder bottomfollow cannot write into is refused too.
* an empty folder: written into.
* a folder with a valid manifest: files listed as written by ``command`` that still have
  their recorded SHA-256 are replaced, or removed when the new output no longer contains
  them. Files listed as another command's results are kept and stay listed (the commands
  write beside each other); a new output name that is one of them is refused unless
  ``force``. A listed file the user changed is refused unless ``force`` when it would be
  replaced or removed; with ``force`` it is overwritten when the new output contains it
  and otherwise left in place (no longer listed). Files not listed are never touched; a
  new output name that collides with one is refused unless ``force``.
* a non-empty folder without a valid manifest: refused unless ``force``; with ``force``
  the files are written (same-named files overwritten) and nothing is deleted.

Whatever the case, the command's own input files (``inputs``) are never overwritten or
removed, even with ``force``; a name that is a folder, or whose parent is a file or a
symlink inside ``out``, is refused even with ``force`` (writing it would need a deletion,
or could write outside ``out``). Every refusal happens before anything is written, and
every refusal message starts with ``--out DIR:``. The mode of a folder that already
existed (``--out .``) is never changed. :func:`check_output_dir` returns what a write
would replace, remove and keep, so that the command line can say so.
"""

from .plan import MANIFEST, OutputDirError, OutputPlan, check_output_dir
from .write import write_output_dir

__all__ = ["MANIFEST", "OutputDirError", "OutputPlan", "check_output_dir", "write_output_dir"]
