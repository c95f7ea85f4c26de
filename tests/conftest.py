"""Pin torch's CPU kernels before any test imports torch, as the ``d2cbrl`` command does, so
that the tests see the bytes a user's run makes on any x86-64 CPU (d2cbrl.kernels)."""

from d2cbrl import kernels

kernels.pin()
