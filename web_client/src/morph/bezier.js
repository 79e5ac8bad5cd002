// Cubic Bezier trajectories and timing curves, on the CPU. The vertex shader in MorphMaterial.js
// evaluates the same formulas on the GPU; tests check both against the engine's definition:
//   B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3
// Tangents become control points by Hermite: P1 = P0 + Ta / 3, P2 = P3 - Tb / 3.

/** Bernstein weights of degree 3 at t, as [w0, w1, w2, w3]. */
export function bernstein3( t ) {

	const s = 1 - t;
	return [ s * s * s, 3 * s * s * t, 3 * s * t * t, t * t * t ];

}

/** Evaluates one cubic Bezier of 3D points (arrays [x, y, z]) at t; writes into out. */
export function bezier3( p0, p1, p2, p3, t, out = [ 0, 0, 0 ] ) {

	const [ w0, w1, w2, w3 ] = bernstein3( t );
	for ( let k = 0; k < 3; k ++ ) out[ k ] = w0 * p0[ k ] + w1 * p1[ k ] + w2 * p2[ k ] + w3 * p3[ k ];
	return out;

}

/** Derivative dB/dt of a cubic Bezier at t. */
export function bezier3Derivative( p0, p1, p2, p3, t, out = [ 0, 0, 0 ] ) {

	const s = 1 - t;
	for ( let k = 0; k < 3; k ++ ) {

		out[ k ] = 3 * s * s * ( p1[ k ] - p0[ k ] ) + 6 * s * t * ( p2[ k ] - p1[ k ] ) + 3 * t * t * ( p3[ k ] - p2[ k ] );

	}

	return out;

}

/**
 * Evaluates packed trajectories: p0..p3 are Float32Array/Array of length 3n (x,y,z per vertex).
 * Returns a Float32Array of 3n positions.
 */
export function evaluateTrajectories( p0, p1, p2, p3, t, out = new Float32Array( p0.length ) ) {

	const [ w0, w1, w2, w3 ] = bernstein3( t );
	for ( let i = 0; i < p0.length; i ++ ) out[ i ] = w0 * p0[ i ] + w1 * p1[ i ] + w2 * p2[ i ] + w3 * p3[ i ];
	return out;

}

/** Hermite tangents to control points: [P1, P2]. */
export function controlPointsFromTangents( p0, p3, tangentA, tangentB ) {

	const p1 = [ 0, 1, 2 ].map( ( k ) => p0[ k ] + tangentA[ k ] / 3 );
	const p2 = [ 0, 1, 2 ].map( ( k ) => p3[ k ] - tangentB[ k ] / 3 );
	return [ p1, p2 ];

}

/** Control points to Hermite tangents: [Ta, Tb]. */
export function tangentsFromControlPoints( p0, p1, p2, p3 ) {

	return [ [ 0, 1, 2 ].map( ( k ) => 3 * ( p1[ k ] - p0[ k ] ) ), [ 0, 1, 2 ].map( ( k ) => 3 * ( p3[ k ] - p2[ k ] ) ) ];

}

/** The straight-line default: control points at 1/3 and 2/3 of the segment. */
export function straightControlPoints( p0, p3 ) {

	return controlPointsFromTangents( p0, p3, [ 0, 1, 2 ].map( ( k ) => p3[ k ] - p0[ k ] ), [ 0, 1, 2 ].map( ( k ) => p3[ k ] - p0[ k ] ) );

}

// ---- timing -------------------------------------------------------------------------------

export const EASING_MODES = { linear: 0, smoothstep: 1, 'cubic-bezier': 2 };

function clamp01( x ) {

	return x < 0 ? 0 : x > 1 ? 1 : x;

}

/**
 * CSS cubic-bezier(x1, y1, x2, y2) timing: the curve from (0,0) to (1,1) with control points
 * (x1,y1), (x2,y2); returns y at the parameter whose x equals the input. x1, x2 in [0, 1].
 */
export function cubicBezierTiming( x1, y1, x2, y2, x ) {

	x = clamp01( x );
	const bx = ( s ) => 3 * ( 1 - s ) * ( 1 - s ) * s * x1 + 3 * ( 1 - s ) * s * s * x2 + s * s * s;
	const by = ( s ) => 3 * ( 1 - s ) * ( 1 - s ) * s * y1 + 3 * ( 1 - s ) * s * s * y2 + s * s * s;
	// x(s) is monotone for x1, x2 in [0, 1]: bisection is exact enough and always converges.
	let lo = 0, hi = 1, s = x;
	for ( let i = 0; i < 40; i ++ ) {

		s = 0.5 * ( lo + hi );
		if ( bx( s ) < x ) lo = s;
		else hi = s;

	}

	return by( 0.5 * ( lo + hi ) );

}

/** Applies an easing description { mode: 'linear'|'smoothstep'|'cubic-bezier', params: [x1,y1,x2,y2] }. */
export function ease( easing, x ) {

	x = clamp01( x );
	const mode = easing && easing.mode ? easing.mode : 'linear';
	switch ( mode ) {

		case 'linear':
			return x;
		case 'smoothstep':
			return x * x * ( 3 - 2 * x );
		case 'cubic-bezier': {

			const p = easing.params || [ 0.25, 0.1, 0.25, 1 ];
			return cubicBezierTiming( p[ 0 ], p[ 1 ], p[ 2 ], p[ 3 ], x );

		}

		default:
			throw new Error( 'bezier: unknown easing mode "' + mode + '"' );

	}

}

/**
 * The trajectory parameter of a vertex with timing window [start, end] at global time t:
 * the global time is mapped into the window, then eased.
 */
export function localTime( t, start = 0, end = 1, easing = null ) {

	const span = end - start;
	const u = span > 0 ? clamp01( ( t - start ) / span ) : ( t >= end ? 1 : 0 );
	return ease( easing, u );

}

/** Playback time for a wall-clock phase: loop wraps, ping-pong reflects, once clamps. */
export function playbackTime( phase, repeat ) {

	switch ( repeat ) {

		case 'loop':
			return phase - Math.floor( phase );
		case 'pingpong': {

			const m = phase - 2 * Math.floor( phase / 2 );
			return m <= 1 ? m : 2 - m;

		}

		case 'once':
		default:
			return clamp01( phase );

	}

}

const NAMED_EASINGS = {
	ease: [ 0.25, 0.1, 0.25, 1.0 ],
	'ease-in': [ 0.42, 0.0, 1.0, 1.0 ],
	'ease-out': [ 0.0, 0.0, 0.58, 1.0 ],
	'ease-in-out': [ 0.42, 0.0, 0.58, 1.0 ],
};

/**
 * Parses the engine's easing text ("linear", "smoothstep", "ease", "ease-in", "ease-out",
 * "ease-in-out", "cubic-bezier(x1, y1, x2, y2)") into { mode, params }.
 */
export function parseEasing( text ) {

	const t = String( text ).replace( /\s+/g, '' ).toLowerCase();
	if ( t === 'linear' || t === 'smoothstep' ) return { mode: t };
	if ( NAMED_EASINGS[ t ] ) return { mode: 'cubic-bezier', params: NAMED_EASINGS[ t ].slice() };
	const m = /^cubic-bezier\(([^)]*)\)$/.exec( t );
	if ( m ) {

		const v = m[ 1 ].split( ',' ).map( Number );
		if ( v.length !== 4 || ! v.every( Number.isFinite ) ) throw new Error( 'bezier: easing "' + text + '" needs four numbers' );
		if ( ! v.every( ( x ) => x >= 0 && x <= 1 ) ) throw new Error( 'bezier: easing "' + text + '": every value must lie in [0, 1]' );
		return { mode: 'cubic-bezier', params: v };

	}

	throw new Error( 'bezier: unknown easing "' + text + '"' );

}
