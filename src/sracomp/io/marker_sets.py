"""The standard marker sets of optical motion capture, by their markers' names: which
markers of a C3D file are the trunk (the torso fit, :mod:`sracomp.io.c3d_markers`), the head
and the arms (the wearer's body, issue 37) when no ``--markers`` are given.

Names (facts of each set's documentation; a subject prefix ``Subject:`` is ignored, case too):

* **Plug-in Gait** (Vicon, upper body): trunk C7, T10, CLAV, STRN, RBAK (LBAK where a lab adds
  it); head LFHD, RFHD, LBHD, RBHD; shoulders LSHO/RSHO, elbows LELB/RELB, wrists
  LWRA/LWRB/RWRA/RWRB, hands LFIN/RFIN.
* **ISB** (Wu et al., J. Biomech. 38 (2005) 981–992, the thorax and shoulder): trunk IJ
  (incisura jugularis), PX (processus xiphoideus), C7, T8; shoulders AC (acromion, L/R
  prefixed as labs write them: LAC, RAC); elbows EL/EM (epicondyles); wrists RS/US (styloids).
* **Qualisys** (Sports Marker Set): trunk SJN (SNJ in some exports), SXS, CV7, TV8 (TV12);
  head HeadL, HeadR, HeadFront, HeadTop; shoulders L/R_SAE; elbows L/R_HLE; wrists L/R_USP,
  L/R_RSP.
* **OptiTrack** (Motive's baseline and conventional skeletons): trunk BackTop, BackLeft,
  BackRight, Chest; head HeadTop, HeadFront, HeadSide; shoulders LShoulderTop/RShoulderTop;
  elbows LElbowOut/RElbowOut; wrists LWristOut/LWristIn, RWristOut/RWristIn; hands
  LHandOut/RHandOut.

Pure: names in, names out.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sracomp.errors import SracompError, name_list


@dataclass(frozen=True)
class MarkerSet:
    """One set's marker names (upper case, no prefix) by body part."""

    name: str
    trunk: tuple[str, ...]
    head: tuple[str, ...] = ()
    arms: dict[str, tuple[str, ...]] = field(default_factory=dict)


MARKER_SETS = (
    MarkerSet("Plug-in Gait", ("C7", "T10", "CLAV", "STRN", "RBAK", "LBAK"),
              ("LFHD", "RFHD", "LBHD", "RBHD"),
              {"shoulder": ("LSHO", "RSHO"), "elbow": ("LELB", "RELB"),
               "wrist": ("LWRA", "LWRB", "RWRA", "RWRB"), "hand": ("LFIN", "RFIN")}),
    MarkerSet("ISB", ("IJ", "PX", "C7", "T8"), (),
              {"shoulder": ("LAC", "RAC", "AC"), "elbow": ("LEL", "LEM", "REL", "REM"),
               "wrist": ("LRS", "LUS", "RRS", "RUS")}),
    MarkerSet("Qualisys", ("SJN", "SNJ", "SXS", "CV7", "TV8", "TV12"),
              ("HEADL", "HEADR", "HEADFRONT", "HEADTOP"),
              {"shoulder": ("L_SAE", "R_SAE"), "elbow": ("L_HLE", "R_HLE"),
               "wrist": ("L_USP", "L_RSP", "R_USP", "R_RSP")}),
    MarkerSet("OptiTrack", ("BACKTOP", "BACKLEFT", "BACKRIGHT", "CHEST"),
              ("HEADTOP", "HEADFRONT", "HEADSIDE"),
              {"shoulder": ("LSHOULDERTOP", "RSHOULDERTOP"),
               "elbow": ("LELBOWOUT", "RELBOWOUT"),
               "wrist": ("LWRISTOUT", "LWRISTIN", "RWRISTOUT", "RWRISTIN"),
               "hand": ("LHANDOUT", "RHANDOUT")}),
)  # fmt: skip

#: Parts of names that look like a trunk marker (listed when no set matches).
TRUNK_HINTS = ("C7", "T8", "T10", "T12", "CLAV", "STRN", "STER", "XIPH", "BAK", "BACK",
               "CHEST", "SJN", "SNJ", "SXS", "CV7", "TV", "IJ", "PX", "SPINE",
               "THORAX")  # fmt: skip


def bare_name(label: str) -> str:
    """A label's name without its ``Subject:`` prefix, padding or case."""
    return label.split(":")[-1].strip(" \x00").upper()


@dataclass(frozen=True)
class Detected:
    """The set found in a file's labels: its name, the trunk labels (as the file writes
    them) and the head and arm labels it has."""

    set_name: str
    trunk: list[str]
    head: list[str]
    arms: dict[str, list[str]]

    def note(self) -> str:
        """One line: which set and which markers."""
        return f"trunk markers of the {self.set_name} set: {', '.join(self.trunk)}"


def detect_marker_set(labels: list[str]) -> Detected | None:
    """The standard set (:data:`MARKER_SETS`) with the most trunk markers among ``labels``,
    if it has three or more; None otherwise."""
    by_name: dict[str, str] = {}
    for label in labels:
        by_name.setdefault(bare_name(label), label)
    best: tuple[int, MarkerSet] | None = None
    for ms in MARKER_SETS:
        hits = sum(n in by_name for n in ms.trunk)
        if hits >= 3 and (best is None or hits > best[0]):
            best = (hits, ms)
    if best is None:
        return None
    ms = best[1]

    def present(names: tuple[str, ...]) -> list[str]:
        return [by_name[n] for n in names if n in by_name]

    return Detected(ms.name, present(ms.trunk), present(ms.head),
                    {part: present(names) for part, names in ms.arms.items()
                     if present(names)})  # fmt: skip


def trunk_markers(labels: list[str], where: str) -> Detected:
    """:func:`detect_marker_set`, or a :class:`~sracomp.errors.SracompError` naming the
    markers of ``labels`` that look like trunk markers (or all of them, when none does)."""
    found = detect_marker_set(labels)
    if found is not None:
        return found
    hinted = [lab for lab in labels if any(h in bare_name(lab) for h in TRUNK_HINTS)]
    listed = hinted or labels
    shown = name_list(listed)
    what = "markers that look like trunk markers" if hinted else "its markers"
    raise SracompError(
        f"{where}: no standard marker set (Plug-in Gait, ISB, Qualisys, OptiTrack) has three "
        f"trunk markers here; give --markers A,B,C (three or more on the torso); {what}: "
        f"{shown or 'none'}"
    )
