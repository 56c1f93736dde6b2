"""IEEE 1609.2 secured messages: the Ieee1609Dot2Data envelope (COER) around a J2735 frame.

- `secured`: parse an envelope (unsecured or signed), wrap a frame unsecured, sign one;
- `certificates`: explicit 1609.2 certificates, their HashedId8 and verification keys;
- `verify`: what a receiver checks (signature, chain, PSID, freshness, replay);
- `pki`: the rig's test PKI (a root CA and the certificates it issues), `python -m rlrws.dot2`;
- `settings`: the signing and verifying sections of the processes' settings;
- `schema` (the ASN.1 modules of `asn/`, compiled for COER) and `timebase` (Time64, Time32).

It imports nothing of the project but `rlrws.common` (`settings` aside, which needs
`rlrws.bus`), so that `rlrws.j2735` can take frames out of envelopes.
"""
