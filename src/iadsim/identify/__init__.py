"""Parameter identification from measured motion (``iadsim identify``): output-error
maximum likelihood with sensitivities through the integrator.  See docs/identify.md.
"""

from iadsim.identify.estimate import fit
from iadsim.identify.records import (
    OUTPUT_COLUMNS,
    Record,
    read_record,
    record_from_trajectory,
    synthetic_record,
)
from iadsim.identify.result import Estimate, FittedRecord, IdentificationResult

__all__ = ["OUTPUT_COLUMNS", "Estimate", "FittedRecord", "IdentificationResult", "Record",
           "fit", "read_record", "record_from_trajectory", "synthetic_record"]
