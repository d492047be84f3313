"""The block registry: one module per block kind, registered by one line in :data:`KINDS`.

Each module holds a :class:`~amblab.sim.blocks._base.Block` instance ``BLOCK`` with everything
about its kind (builder method, layout, kernel steps, python-control twin, certification facts,
C emitter). :class:`~amblab.sim.program.LoopBuilder`, the lowering, :mod:`amblab.sim.lti`,
:mod:`amblab.sim.certify`, the kernel's dispatch and :mod:`amblab.codegen` iterate over
:data:`BLOCKS`; adding a block kind is one new module and one line below, or, from a user's
own package, one call of :func:`register` with the kind's ``Block`` instance. The kind's name
is its ``Block.kind`` (the builder method's name defaults to it); its kernel opcode is given
by the registry (the order of registration), never picked by hand.
"""

from __future__ import annotations

from importlib import import_module

from ...errors import ConfigError
from ._base import OPCODE_SPAN, Block, BlockSpec, Layout, LtiContext, Piece

__all__ = ["BLOCKS", "BY_OPCODE", "KINDS", "Block", "BlockSpec", "Layout", "LtiContext",
           "Piece", "register"]

#: registered block modules (``amblab.sim.blocks.<name>``), one line each
KINDS = (
    "plant",
    "lti",
    "sum",
    "gain",
    "gate",
    "tv_sos",
    "angle_lti",
    "modulate",
    "sched_lti",
    "resonator",
    "zpec_gain",
    "gnf",
    "angle_rc",
    "delay",
    "saturation",
    "touchdown",
    "divergence",
    "quantize",
    "slew",
    "nl_rotor",
    "flex_rotor",
)


#: block kind -> Block, in registration order
BLOCKS: dict[str, Block] = {}
#: kernel opcode (of every variant) -> Block
BY_OPCODE: dict[int, Block] = {}


def register(block: Block) -> Block:
    """Add a block kind to the registry (built-in kinds at import; a user's package calls it
    once with its own ``Block`` instance, before building loops with it).

    The kind's opcode is the next free one (``Block.opcode``, set here); its builder method
    (``Block.method``, default the kind's name) becomes a :class:`~amblab.sim.program.
    LoopBuilder` method. Kernels are generated for the kinds a program uses when it first
    runs (:func:`amblab.sim.kernel.kernel_of`), so a kind registered later runs like the
    built-in ones.

    Raises
    ------
    ConfigError
        A kind or method already registered, a kind that is not an identifier, a block
        without ``add``/``lower``/``output``, or the registry full.
    """
    kind = getattr(block, "kind", "")
    if not isinstance(block, Block) or not isinstance(kind, str) or not kind.isidentifier():
        raise ConfigError("register(block).kind", kind, "a Block instance whose kind is an "
                          "identifier")
    method = block.method or kind
    if kind in BLOCKS or any(b.method == method for b in BLOCKS.values()):
        raise ConfigError("register(block).kind", kind,
                          f"a kind and method not registered yet (registered: {list(BLOCKS)})")
    if block.output is None or type(block).lower is Block.lower or \
            getattr(block.add, "__func__", block.add) is getattr(Block.add, "__func__",
                                                                  Block.add):
        raise ConfigError(f"register({kind})", type(block).__name__,
                          "a Block with add, lower and an output step")
    opcode = len(BLOCKS)
    if opcode >= OPCODE_SPAN:
        raise ConfigError(f"register({kind})", opcode, f"at most {OPCODE_SPAN} block kinds")
    block.method, block.opcode = method, opcode
    BLOCKS[kind] = block
    for v in block.variants or (None,):
        BY_OPCODE[block.piece_opcode(v)] = block
    return block


for _mod in KINDS:
    register(import_module(f"{__name__}.{_mod}").BLOCK)
