"""What places are called in each kind of building, and helpers that hand out unique names."""

from __future__ import annotations

import string

import numpy as np

HOSPITAL_DEPARTMENTS = (
    "Radiology", "Cardiology", "Emergency", "Pharmacy", "Outpatients", "Laboratory", "Oncology", "Neurology",
    "Paediatrics", "Maternity", "Orthopaedics", "Dermatology", "Physiotherapy", "Ophthalmology", "Urology",
    "Haematology", "Dialysis", "Endoscopy", "Day Surgery", "Intensive Care", "Blood Tests", "X-Ray", "MRI",
    "Ultrasound", "Admissions", "Medical Records", "Gastroenterology", "Rheumatology", "Audiology", "Dental",
    "Fracture Clinic", "Respiratory", "Nuclear Medicine", "Renal Unit", "Stroke Unit", "Coronary Care",
    "Diabetes Centre", "Pain Clinic", "Occupational Therapy", "Speech Therapy", "Chapel", "Patient Advice",
)
AIRPORT_SERVICES = (
    "Duty Free", "Food Court", "Lounge", "Pharmacy", "Prayer Room", "Currency Exchange", "Business Lounge",
    "Bookshop", "Bar", "Family Room", "Medical Centre", "Kids Play Area", "Quiet Room", "Cafe", "Chemist",
    "Electronics", "Fashion", "Restaurant", "Spa", "Smoking Area", "Lost Property", "Transfer Desk",
)
AIRPORT_LANDSIDE = (
    "Ticket Office", "Left Luggage", "Car Rental", "Cafe Landside", "Bank", "Police", "Post Office",
    "Meeting Point", "Taxi Rank", "Bus Station", "Train Station", "Hotel Shuttle",
)
OFFICE_TREES = (
    "Oak", "Ash", "Birch", "Cedar", "Elm", "Maple", "Pine", "Willow", "Beech", "Cherry", "Hazel", "Larch",
    "Rowan", "Yew", "Alder", "Poplar", "Spruce", "Sycamore", "Chestnut", "Linden", "Juniper", "Magnolia",
    "Cypress", "Holly", "Laurel", "Olive", "Walnut", "Aspen", "Fir", "Hawthorn", "Acacia", "Baobab",
)
OFFICE_SERVICES = (
    "Kitchen", "Print Room", "Mail Room", "Library", "Quiet Room", "Wellness Room", "Board Room",
    "Training Room", "IT Help Desk", "HR", "Finance", "Legal", "Facilities", "Canteen", "Lockers",
    "Phone Booths", "Focus Room", "Studio", "Game Room", "First Aid",
)


class NameDeck:
    """Hands out the names of a list in a random order, then numbered ones ("Clinic 3") when it runs out."""

    def __init__(self, names: tuple[str, ...], rng: np.random.Generator, overflow: str) -> None:
        self._names = [names[i] for i in rng.permutation(len(names))]
        self._overflow = overflow
        self._count = 0

    def draw(self) -> str:
        self._count += 1
        if self._count <= len(self._names):
            return self._names[self._count - 1]
        return f"{self._overflow} {self._count - len(self._names)}"


def room_number(floor: int, index: int) -> str:
    """"Room 214" for room 14 on floor 2; four digits once a floor has more than 99 rooms."""
    return f"Room {floor}{index:02d}" if index < 100 else f"Room {floor}{index:03d}"


def ward_name(floor: int, index: int) -> str:
    """"Ward 3A", "Ward 3B", ... "Ward 3Z", then "Ward 4A"."""
    return f"Ward {floor + index // 26}{string.ascii_uppercase[index % 26]}"


def letter(index: int) -> str:
    """"A", "B", ... "Z", "AA", "AB", ...: corridor and pier letters."""
    letters = string.ascii_uppercase
    return letters[index] if index < 26 else letters[index // 26 - 1] + letters[index % 26]
