"""amblab: active magnetic bearing rotor systems toolkit."""

__version__ = "0.1.0"
