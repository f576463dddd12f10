"""What places are called in each kind of building, and helpers that hand out unique names."""

from __future__ import annotations

import math
import string
from collections import Counter

import numpy as np

HOSPITAL_DEPARTMENTS = (  # the first six lead
    "Radiology",
    "Cardiology",
    "Emergency",
    "Pharmacy",
    "Outpatients",
    "Laboratory",
    "Oncology",
    "Neurology",
    "Paediatrics",
    "Maternity",
    "Orthopaedics",
    "Dermatology",
    "Physiotherapy",
    "Ophthalmology",
    "Urology",
    "Haematology",
    "Dialysis",
    "Endoscopy",
    "Day Surgery",
    "Intensive Care",
    "Blood Tests",
    "X-Ray",
    "MRI",
    "Ultrasound",
    "Admissions",
    "Medical Records",
    "Gastroenterology",
    "Rheumatology",
    "Audiology",
    "Dental",
    "Fracture Clinic",
    "Respiratory",
    "Nuclear Medicine",
    "Renal Unit",
    "Stroke Unit",
    "Coronary Care",
    "Diabetes Centre",
    "Pain Clinic",
    "Occupational Therapy",
    "Speech Therapy",
    "Chapel",
    "Patient Advice",
)
AIRPORT_SERVICES = (  # the first three lead
    "Duty Free",
    "Food Court",
    "Lounge",
    "Pharmacy",
    "Prayer Room",
    "Currency Exchange",
    "Business Lounge",
    "Bookshop",
    "Bar",
    "Family Room",
    "Medical Centre",
    "Kids Play Area",
    "Quiet Room",
    "Cafe",
    "Chemist",
    "Electronics",
    "Fashion",
    "Restaurant",
    "Spa",
    "Smoking Area",
    "Lost Property",
    "Transfer Desk",
)
AIRPORT_LANDSIDE = (
    "Ticket Office",
    "Left Luggage",
    "Car Rental",
    "Cafe Landside",
    "Bank",
    "Police",
    "Post Office",
    "Meeting Point",
    "Taxi Rank",
    "Bus Station",
    "Train Station",
    "Hotel Shuttle",
)
OFFICE_TREES = (
    "Oak",
    "Ash",
    "Birch",
    "Cedar",
    "Elm",
    "Maple",
    "Pine",
    "Willow",
    "Beech",
    "Cherry",
    "Hazel",
    "Larch",
    "Rowan",
    "Yew",
    "Alder",
    "Poplar",
    "Spruce",
    "Sycamore",
    "Chestnut",
    "Linden",
    "Juniper",
    "Magnolia",
    "Cypress",
    "Holly",
    "Laurel",
    "Olive",
    "Walnut",
    "Aspen",
    "Fir",
    "Hawthorn",
    "Acacia",
    "Baobab",
)
OFFICE_SERVICES = (
    "Kitchen",
    "Print Room",
    "Mail Room",
    "Library",
    "Quiet Room",
    "Wellness Room",
    "Board Room",
    "Training Room",
    "IT Help Desk",
    "HR",
    "Finance",
    "Legal",
    "Facilities",
    "Canteen",
    "Lockers",
    "Phone Booths",
    "Focus Room",
    "Studio",
    "Game Room",
    "First Aid",
)


class NameDeck:
    """Hands out names in a random order, then numbered ones ("Clinic 3") when it runs out.

    The first ``lead`` names are the ones every building of the kind has (a hospital's Radiology), so they
    come first, in a random order among themselves.
    """

    def __init__(
        self, names: tuple[str, ...], rng: np.random.Generator, overflow: str, lead: int = 0
    ) -> None:
        head, tail = names[:lead], names[lead:]
        self._names = [head[i] for i in rng.permutation(len(head))] + [
            tail[i] for i in rng.permutation(len(tail))
        ]
        self._overflow = overflow
        self._count = 0

    def draw(self) -> str:
        self._count += 1
        if self._count <= len(self._names):
            return self._names[self._count - 1]
        return f"{self._overflow} {self._count - len(self._names)}"


def room_number(floor: int, index: int) -> str:
    """The number plate of room 14 on floor 2 is "Room 214"; a floor's rooms past 99 get four digits."""
    return f"Room {floor}{index:02d}" if index < 100 else f"Room {floor}{index:03d}"


def ward_name(floor: int, index: int) -> str:
    """Ward names in order: "Ward 3A", "Ward 3B", ... "Ward 3Z", then "Ward 4A"."""
    return f"Ward {floor + index // 26}{string.ascii_uppercase[index % 26]}"


def letter(index: int) -> str:
    """Corridor and pier letters: "A", "B", ... "Z", "AA", "AB", ..."""
    letters = string.ascii_uppercase
    return letters[index] if index < 26 else letters[index // 26 - 1] + letters[index % 26]


def compass_name(position: tuple[float, float], bounds: tuple[float, float, float, float]) -> str:
    """Compass words ("North", "South East", "Central") for a point, relative to the middle of ``bounds``."""
    cx, cy = (bounds[0] + bounds[2]) / 2.0, (bounds[1] + bounds[3]) / 2.0
    dx = (position[0] - cx) / max((bounds[2] - bounds[0]) / 2.0, 1e-6)
    dy = (position[1] - cy) / max((bounds[3] - bounds[1]) / 2.0, 1e-6)
    if math.hypot(dx, dy) < 0.25:
        return "Central"
    sector = int(round(math.atan2(dy, dx) / (math.pi / 4))) % 8
    return ("East", "North East", "North", "North West", "West", "South West", "South", "South East")[sector]


def unique_place_names(requests: list, goals: list, bounds: tuple) -> list[str]:
    """Final place names: repeated amenities get a compass word ("Toilets North"), then a number.

    ``requests`` have ``base``, ``repeatable`` (an amenity that may recur) and ``position``; ``goals`` hold
    each request's goal, or None where it found none.
    """
    kept = [r for r, g in zip(requests, goals, strict=True) if g is not None]
    counts = Counter(r.base for r in kept)
    names = []
    for r, g in zip(requests, goals, strict=True):
        if g is None:
            names.append("")
        elif r.repeatable and counts[r.base] > 1:
            names.append(f"{r.base} {compass_name(g, bounds)}")
        else:
            names.append(r.base)
    return dedupe(names)


def dedupe(names: list[str]) -> list[str]:
    used: set[str] = set()
    out = []
    for name in names:
        unique, number = name, 2
        while name and unique in used:
            unique, number = f"{name} {number}", number + 1
        used.add(unique)
        out.append(unique)
    return out
