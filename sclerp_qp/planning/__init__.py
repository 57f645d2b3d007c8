"""Planning: options, the pinv and qp planners, the repairs, evaluation and the result."""
