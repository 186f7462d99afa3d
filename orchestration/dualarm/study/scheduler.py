"""An existing Dask scheduler (``--scheduler``): its TLS, and a first answer within a bound.

Dask's connect timeout (``distributed.comm.timeouts.connect``, and ``Client(timeout=...)``)
covers opening the connection, not the handshake after it: ``distributed.comm.core.connect``
reads the peer's handshake without a timeout, on purpose. A port that accepts and never
answers would hold the client for ever, and a service of another protocol makes Dask read its
first bytes as a message length (``Unable to allocate 3.07 EiB``). So before the study's client
connects, :func:`check_scheduler` asks the address who it is, through Dask's own comm with the
client's TLS, all within :data:`HANDSHAKE_TIMEOUT`; anything but a scheduler's answer is one
line that says what was found.

TLS (``tls://``): Dask's client needs the cluster's CA certificate and a certificate (and key)
of its own, mutual TLS (:class:`distributed.security.Security`). ``--tls-ca-file``,
``--tls-cert`` and ``--tls-key`` give them as Dask's configuration
(``distributed.comm.tls.ca-file``, ``distributed.comm.tls.client.cert``, ``.client.key``) for
the study's client, :func:`tls_settings`; without them, Dask's configuration (its YAML files,
``DASK_DISTRIBUTED__COMM__TLS__...`` variables) is used as it is.
"""
from __future__ import annotations

import asyncio
from pathlib import Path

import dask
from distributed.comm import parse_address, registry
from distributed.security import Security

__all__ = ["HANDSHAKE_TIMEOUT", "TLS_OPTIONS", "tls_settings", "check_scheduler"]

#: [s] The bound on reaching a scheduler: connecting, Dask's handshake and its answer to who it is.
HANDSHAKE_TIMEOUT = 20.0
#: The TLS options and the Dask configuration key each sets.
TLS_OPTIONS = {"--tls-ca-file": "distributed.comm.tls.ca-file", "--tls-cert": "distributed.comm.tls.client.cert",
               "--tls-key": "distributed.comm.tls.client.key"}


def _readable(option: str, path: str) -> str:
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise ValueError(f"{option} {path}: {exc.strerror or exc}") from None
    return str(Path(path).resolve())


def tls_settings(scheduler: str | None, files: dict[str, str | None]) -> dict[str, str]:
    """The Dask configuration the study's client connects with: ``files`` (option -> path or
    None, the keys of :data:`TLS_OPTIONS`) as Dask's keys. ValueError for a file that cannot be
    read, TLS options without a ``tls://`` scheduler, or a ``tls://`` scheduler without a CA and a
    certificate in the options or Dask's configuration."""
    given = {option: path for option, path in files.items() if path is not None}
    scheme = parse_address(scheduler)[0] if scheduler is not None else None
    if given and scheme != "tls":
        where = f"--scheduler {scheduler} is {scheme}://" if scheduler is not None else "the local cluster has none"
        raise ValueError(f"{', '.join(given)}: TLS options are for a tls:// scheduler ({where})")
    settings = {TLS_OPTIONS[option]: _readable(option, path) for option, path in given.items()}
    if scheme == "tls":
        with dask.config.set(settings):
            security = Security()
        if not (security.tls_ca_file and security.tls_client_cert):
            raise ValueError(f"--scheduler {scheduler}: TLS needs the cluster's CA certificate and this client's "
                             f"certificate and key: give --tls-ca-file, --tls-cert and --tls-key, or Dask's "
                             f"distributed.comm.tls.ca-file, .client.cert and .client.key (docs/studies.md)")
    return settings


async def _identity(address: str, reached: list) -> object:
    """The answer of ``address`` to Dask's handshake and an ``identity`` request. Dask's own
    :func:`distributed.comm.connect` does the same, but its handshake cannot be told from the
    connection when it hangs: ``reached`` records the connection made."""
    scheme, location = parse_address(address)
    connector = registry.get_backend(scheme).get_connector()
    comm = await connector.connect(location, deserialize=True, **Security().get_connection_args("client"))
    reached.append(comm)
    try:
        comm.local_info = comm.handshake_info()
        await comm.write(comm.local_info)
        comm.remote_info = await comm.read()
        comm.handshake_options = comm.handshake_configuration(comm.local_info, comm.remote_info)
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def check_scheduler(address: str, timeout: float = HANDSHAKE_TIMEOUT) -> None:
    """Check, within ``timeout`` seconds, that a Dask scheduler answers at ``address`` (with the
    TLS of Dask's configuration); ValueError saying what was found instead."""
    reached: list = []
    try:
        answer = asyncio.run(asyncio.wait_for(_identity(address, reached), timeout))
    except (asyncio.TimeoutError, TimeoutError):
        if reached:
            raise ValueError(f"--scheduler {address}: the connection was accepted, but no Dask handshake came "
                             f"back within {timeout:g} s: is a Dask scheduler listening there (tls:// if it "
                             f"uses TLS)?") from None
        raise ValueError(f"--scheduler {address}: no connection within {timeout:g} s") from None
    except MemoryError:   # Dask read another protocol's first bytes as a message length
        answer = None
    except Exception as exc:   # the comm's errors: refused, TLS, closed, garbled
        if not reached:   # Dask's CommClosedError says "in <TCPConnector object at 0x...>": the cause says it
            raise ValueError(f"--scheduler {address}: cannot connect: {exc.__cause__ or exc}") from None
        answer = None
    if not isinstance(answer, dict) or "type" not in answer:
        raise ValueError(f"--scheduler {address}: the service there does not answer as Dask does (another "
                         f"program on that port, or a scheduler that takes tls:// only?)")
    if answer["type"] != "Scheduler":
        raise ValueError(f"--scheduler {address}: that is a Dask {answer['type']}, not a scheduler: give the "
                         f"scheduler's address")
