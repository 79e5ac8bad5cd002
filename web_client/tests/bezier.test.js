import { describe, expect, it } from 'vitest';
import {
	bernstein3, bezier3, bezier3Derivative, controlPointsFromTangents, cubicBezierTiming, ease,
	evaluateTrajectories, localTime, parseEasing, playbackTime, straightControlPoints, tangentsFromControlPoints,
} from '../src/morph/bezier.js';
import { MORPH_GLSL } from '../src/morph/MorphMaterial.js';

const P0 = [ 0, 0, 0 ], P1 = [ 1, 2, 0 ], P2 = [ 3, 2, 1 ], P3 = [ 4, 0, 2 ];

function engineBezier( p0, p1, p2, p3, t ) {

	// B(t) = (1-t)^3 P0 + 3(1-t)^2 t P1 + 3(1-t) t^2 P2 + t^3 P3, written out independently.
	return [ 0, 1, 2 ].map( ( k ) => Math.pow( 1 - t, 3 ) * p0[ k ] + 3 * Math.pow( 1 - t, 2 ) * t * p1[ k ] + 3 * ( 1 - t ) * t * t * p2[ k ] + Math.pow( t, 3 ) * p3[ k ] );

}

describe( 'cubic Bezier', () => {

	it( 'matches hand-computed values', () => {

		// t = 1/4: weights 27/64, 27/64, 9/64, 1/64
		expect( bernstein3( 0.25 ) ).toEqual( [ 27 / 64, 27 / 64, 9 / 64, 1 / 64 ] );
		const b = bezier3( P0, P1, P2, P3, 0.25 );
		expect( b[ 0 ] ).toBeCloseTo( 0.90625, 14 );
		expect( b[ 1 ] ).toBeCloseTo( 1.125, 14 );
		expect( b[ 2 ] ).toBeCloseTo( 0.171875, 14 );
		// t = 1/2: (P0 + 3 P1 + 3 P2 + P3) / 8
		expect( bezier3( P0, P1, P2, P3, 0.5 ) ).toEqual( [ 2, 1.5, 0.625 ] );

	} );

	it( 'is exact at the ends and agrees with the formula everywhere', () => {

		expect( bezier3( P0, P1, P2, P3, 0 ) ).toEqual( P0 );
		expect( bezier3( P0, P1, P2, P3, 1 ) ).toEqual( P3 );
		for ( let i = 0; i <= 20; i ++ ) {

			const t = i / 20;
			const a = bezier3( P0, P1, P2, P3, t ), e = engineBezier( P0, P1, P2, P3, t );
			for ( let k = 0; k < 3; k ++ ) expect( a[ k ] ).toBeCloseTo( e[ k ], 12 );

		}

	} );

	it( 'weights sum to one', () => {

		for ( let i = 0; i <= 10; i ++ ) expect( bernstein3( i / 10 ).reduce( ( x, y ) => x + y, 0 ) ).toBeCloseTo( 1, 15 );

	} );

	it( 'derivative matches finite differences and the Hermite tangents at the ends', () => {

		const h = 1e-6;
		for ( const t of [ 0.1, 0.5, 0.9 ] ) {

			const d = bezier3Derivative( P0, P1, P2, P3, t );
			const a = bezier3( P0, P1, P2, P3, t + h ), b = bezier3( P0, P1, P2, P3, t - h );
			for ( let k = 0; k < 3; k ++ ) expect( d[ k ] ).toBeCloseTo( ( a[ k ] - b[ k ] ) / ( 2 * h ), 5 );

		}

		const [ ta, tb ] = tangentsFromControlPoints( P0, P1, P2, P3 );
		expect( bezier3Derivative( P0, P1, P2, P3, 0 ) ).toEqual( ta );
		expect( bezier3Derivative( P0, P1, P2, P3, 1 ) ).toEqual( tb );

	} );

	it( 'Hermite tangents round-trip: P1 = P0 + Ta/3, P2 = P3 - Tb/3', () => {

		const [ p1, p2 ] = controlPointsFromTangents( P0, P3, [ 3, 6, 0 ], [ 3, - 6, 3 ] );
		expect( p1 ).toEqual( P1 );
		expect( p2 ).toEqual( P2 );
		const [ ta, tb ] = tangentsFromControlPoints( P0, p1, p2, P3 );
		expect( ta ).toEqual( [ 3, 6, 0 ] );
		expect( tb ).toEqual( [ 3, - 6, 3 ] );

	} );

	it( 'straight default moves linearly', () => {

		const [ p1, p2 ] = straightControlPoints( P0, P3 );
		for ( const t of [ 0.2, 0.5, 0.7 ] ) {

			const b = bezier3( P0, p1, p2, P3, t );
			for ( let k = 0; k < 3; k ++ ) expect( b[ k ] ).toBeCloseTo( P0[ k ] + t * ( P3[ k ] - P0[ k ] ), 12 );

		}

	} );

	it( 'packed evaluation equals per-vertex evaluation', () => {

		const p0 = new Float32Array( [ ...P0, 1, 1, 1 ] ), p1 = new Float32Array( [ ...P1, 2, 1, 1 ] );
		const p2 = new Float32Array( [ ...P2, 2, 2, 1 ] ), p3 = new Float32Array( [ ...P3, 2, 2, 2 ] );
		const out = evaluateTrajectories( p0, p1, p2, p3, 0.3 );
		const second = bezier3( [ 1, 1, 1 ], [ 2, 1, 1 ], [ 2, 2, 1 ], [ 2, 2, 2 ], 0.3 );
		const first = bezier3( P0, P1, P2, P3, 0.3 );
		[ ...first, ...second ].forEach( ( v, i ) => expect( out[ i ] ).toBeCloseTo( v, 5 ) );

	} );

	it( 'the vertex shader uses the same Bernstein form', () => {

		expect( MORPH_GLSL ).toContain( 's * s * s * p0 + 3.0 * s * s * t * p1 + 3.0 * s * t * t * p2 + t * t * t * p3' );

	} );

} );

describe( 'timing', () => {

	it( 'easing curves are monotone with fixed ends', () => {

		for ( const text of [ 'linear', 'smoothstep', 'ease', 'ease-in', 'ease-out', 'ease-in-out', 'cubic-bezier(0.1, 0.7, 0.9, 0.2)' ] ) {

			const e = parseEasing( text );
			expect( ease( e, 0 ) ).toBeCloseTo( 0, 9 );
			expect( ease( e, 1 ) ).toBeCloseTo( 1, 9 );
			let last = - 1;
			for ( let i = 0; i <= 100; i ++ ) {

				const y = ease( e, i / 100 );
				expect( y ).toBeGreaterThanOrEqual( last - 1e-12 );
				last = y;

			}

		}

	} );

	it( 'smoothstep and cubic-bezier match their definitions', () => {

		expect( ease( { mode: 'smoothstep' }, 0.25 ) ).toBeCloseTo( 3 * 0.0625 - 2 * 0.015625, 14 );
		// cubic-bezier(0, 0, 1, 1) is the identity
		for ( const x of [ 0.1, 0.37, 0.8 ] ) expect( cubicBezierTiming( 0, 0, 1, 1, x ) ).toBeCloseTo( x, 9 );
		// the symmetric ease-in-out passes through (0.5, 0.5)
		expect( ease( parseEasing( 'ease-in-out' ), 0.5 ) ).toBeCloseTo( 0.5, 9 );
		// CSS ease at x = 0.5 (a reference value of the standard curve)
		expect( ease( parseEasing( 'ease' ), 0.5 ) ).toBeCloseTo( 0.8024033877399112, 6 );

	} );

	it( 'rejects bad easing text like the engine', () => {

		expect( () => parseEasing( 'bouncy' ) ).toThrow( /unknown easing/ );
		expect( () => parseEasing( 'cubic-bezier(1.5, 0, 0, 1)' ) ).toThrow( /\[0, 1\]/ );
		expect( () => parseEasing( 'cubic-bezier(1, 0)' ) ).toThrow( /four numbers/ );

	} );

	it( 'per-vertex windows: easing(clamp((time - start) / (end - start)))', () => {

		expect( localTime( 0.1, 0.2, 0.6 ) ).toBe( 0 );
		expect( localTime( 0.4, 0.2, 0.6 ) ).toBeCloseTo( 0.5, 14 );
		expect( localTime( 0.9, 0.2, 0.6 ) ).toBe( 1 );
		expect( localTime( 0.4, 0.2, 0.6, { mode: 'smoothstep' } ) ).toBeCloseTo( 0.5, 14 );
		expect( localTime( 0.3, 0.2, 0.6, { mode: 'smoothstep' } ) ).toBeCloseTo( 0.15625, 14 );

	} );

	it( 'playback repeat modes', () => {

		expect( playbackTime( 1.25, 'loop' ) ).toBeCloseTo( 0.25, 14 );
		expect( playbackTime( 1.25, 'pingpong' ) ).toBeCloseTo( 0.75, 14 );
		expect( playbackTime( 2.25, 'pingpong' ) ).toBeCloseTo( 0.25, 14 );
		expect( playbackTime( 1.25, 'once' ) ).toBe( 1 );

	} );

} );
