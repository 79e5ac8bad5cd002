// Keyframed trajectories (stream payload format 3, proto/stream-frames.md): what as-rigid-as-possible
// jobs stream as their final frames. Every merged vertex has K keys, key 0 on A (P0) and key K-1 on
// B (P3); the inner keys come as offsets from the straight line,
//   key_k = offset_k + (1 - s_k) P0 + s_k P3,   s_k = k / (K - 1),   offset_0 = offset_{K-1} = 0,
// stored interleaved per vertex: components 3(k-1) .. 3(k-1)+2 of `key_offsets` hold offset_k for
// k = 1 .. K-2. At morph time t:
//   s = t (K - 1),  k = min( floor( s ), K - 2 ),  u = s - k,  p = (1 - u) key_k + u key_{k+1}
// which, since (1 - u) s_k + u s_{k+1} = t, is
//   p = (1 - t) P0 + t P3 + (1 - u) offset_k + u offset_{k+1}.
// That is how the page draws them (KeyframeMaterial): two offset attributes, the keys k and k+1 of
// the segment t lies in, gathered here only when t enters another segment, and the lerps in the
// vertex shader; inside a segment a new t is two uniforms. Timing and easing are baked into the keys.
// Normals turn with each vertex's rotation vector r (axis times angle, A to B):
//   n(t) = normalize( (1 - t) Rot( t r ) n_a + t Rot( (t - 1) r ) n_b ).

const PREFIX = 'keyframes: ';

/** The segment of morph time t among K keys: { k, u } with key k and k + 1 around t, u in [0, 1]. */
export function keyframeSegment( t, keyframes ) {

	if ( ! ( keyframes >= 2 ) ) throw new Error( PREFIX + 'need at least 2 keyframes, got ' + keyframes );
	const x = t <= 0 ? 0 : t >= 1 ? 1 : t;
	let s = x * ( keyframes - 1 );
	// t = k / (K - 1) times (K - 1) can land a rounding error below k: a key time is that key.
	const r = Math.round( s );
	if ( Math.abs( s - r ) < 1e-9 ) s = r;
	const k = Math.min( Math.floor( s ), keyframes - 2 );
	return { k, u: s - k };

}

/**
 * Writes offset_k of every vertex (3 components each) into `out` (length 3n): zero for the end
 * keys, else the vertex's components from the interleaved `offsets` (3 (K - 2) per vertex).
 */
export function gatherKeyOffset( offsets, keyframes, k, out ) {

	if ( k <= 0 || k >= keyframes - 1 || ! offsets ) {

		out.fill( 0 );
		return out;

	}

	const stride = 3 * ( keyframes - 2 ), at = 3 * ( k - 1 ), n = out.length / 3;
	for ( let v = 0, i = at, o = 0; v < n; v ++, i += stride, o += 3 ) {

		out[ o ] = offsets[ i ];
		out[ o + 1 ] = offsets[ i + 1 ];
		out[ o + 2 ] = offsets[ i + 2 ];

	}

	return out;

}

/** Key k of every vertex as absolute positions (3n floats). */
export function keyPositions( p0, p3, offsets, keyframes, k, out = new Float32Array( p0.length ) ) {

	gatherKeyOffset( offsets, keyframes, k, out );
	const s = k / ( keyframes - 1 );
	for ( let i = 0; i < out.length; i ++ ) out[ i ] += ( 1 - s ) * p0[ i ] + s * p3[ i ];
	return out;

}

/** Every vertex's position at morph time t (3n floats), by the formula above. */
export function evaluateKeyframePositions( p0, p3, offsets, keyframes, t, out = new Float32Array( p0.length ) ) {

	const { k, u } = keyframeSegment( t, keyframes );
	const x = t <= 0 ? 0 : t >= 1 ? 1 : t;
	const stride = 3 * ( keyframes - 2 );
	const lo = k >= 1 ? 3 * ( k - 1 ) : - 1; // offset_k's components, or none (key 0)
	const hi = k + 1 <= keyframes - 2 ? 3 * k : - 1; // offset_{k+1}'s, or none (the last key)
	const n = p0.length / 3;
	for ( let v = 0; v < n; v ++ ) {

		const base = v * stride;
		for ( let c = 0; c < 3; c ++ ) {

			const i = 3 * v + c;
			let p = ( 1 - x ) * p0[ i ] + x * p3[ i ];
			if ( lo >= 0 ) p += ( 1 - u ) * offsets[ base + lo + c ];
			if ( hi >= 0 ) p += u * offsets[ base + hi + c ];
			out[ i ] = p;

		}

	}

	return out;

}

/** Rotates v ([x, y, z]) by the rotation vector w (axis times angle in radians; Rodrigues). */
export function rotateByVector( wx, wy, wz, vx, vy, vz, out = [ 0, 0, 0 ] ) {

	const angle = Math.hypot( wx, wy, wz );
	if ( angle < 1e-12 ) {

		out[ 0 ] = vx;
		out[ 1 ] = vy;
		out[ 2 ] = vz;
		return out;

	}

	const kx = wx / angle, ky = wy / angle, kz = wz / angle;
	const c = Math.cos( angle ), s = Math.sin( angle );
	const d = ( kx * vx + ky * vy + kz * vz ) * ( 1 - c );
	out[ 0 ] = vx * c + ( ky * vz - kz * vy ) * s + kx * d;
	out[ 1 ] = vy * c + ( kz * vx - kx * vz ) * s + ky * d;
	out[ 2 ] = vz * c + ( kx * vy - ky * vx ) * s + kz * d;
	return out;

}

/**
 * Every vertex's unit normal at morph time t (3n floats) from its normals on A and B and its
 * rotation vector (all 3n floats; no rotation: the plain blend, renormalized).
 */
export function evaluateKeyframeNormals( normalA, normalB, rotation, t, out = new Float32Array( normalA.length ) ) {

	const x = t <= 0 ? 0 : t >= 1 ? 1 : t;
	const ra = [ 0, 0, 0 ], rb = [ 0, 0, 0 ];
	const n = normalA.length / 3;
	for ( let v = 0; v < n; v ++ ) {

		const i = 3 * v;
		const wx = rotation ? rotation[ i ] : 0, wy = rotation ? rotation[ i + 1 ] : 0, wz = rotation ? rotation[ i + 2 ] : 0;
		rotateByVector( x * wx, x * wy, x * wz, normalA[ i ], normalA[ i + 1 ], normalA[ i + 2 ], ra );
		rotateByVector( ( x - 1 ) * wx, ( x - 1 ) * wy, ( x - 1 ) * wz, normalB[ i ], normalB[ i + 1 ], normalB[ i + 2 ], rb );
		let nx = ( 1 - x ) * ra[ 0 ] + x * rb[ 0 ], ny = ( 1 - x ) * ra[ 1 ] + x * rb[ 1 ], nz = ( 1 - x ) * ra[ 2 ] + x * rb[ 2 ];
		const len = Math.hypot( nx, ny, nz );
		if ( len > 0 ) {

			nx /= len;
			ny /= len;
			nz /= len;

		}

		out[ i ] = nx;
		out[ i + 1 ] = ny;
		out[ i + 2 ] = nz;

	}

	return out;

}

/** The box { min: [x,y,z], max: [x,y,z] } around every key of every vertex (the whole motion). */
export function keyframeMotionBox( p0, p3, offsets, keyframes ) {

	const min = [ Infinity, Infinity, Infinity ], max = [ - Infinity, - Infinity, - Infinity ];
	const stride = 3 * ( keyframes - 2 );
	const n = p0.length / 3;
	for ( let v = 0; v < n; v ++ ) {

		for ( let k = 0; k < keyframes; k ++ ) {

			const s = k / ( keyframes - 1 );
			const inner = k >= 1 && k <= keyframes - 2 && offsets;
			for ( let c = 0; c < 3; c ++ ) {

				const i = 3 * v + c;
				const p = ( 1 - s ) * p0[ i ] + s * p3[ i ] + ( inner ? offsets[ v * stride + 3 * ( k - 1 ) + c ] : 0 );
				if ( p < min[ c ] ) min[ c ] = p;
				if ( p > max[ c ] ) max[ c ] = p;

			}

		}

	}

	return { min, max };

}
