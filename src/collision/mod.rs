//! Link collisions over the platform orientation φ: analytic distances and parry2d queries.
