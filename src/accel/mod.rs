//! Ray–scene intersection: a safe API over Embree 4.
